# Fault case of the second packaged example: star tracker x-axis drift of 5e-6 per s in q_x (attitude error rate 1e-5 rad/s) from t = 150 s:
# a tracker following a false star (or a thermal-elastic boresight shift), 1.5e-3 rad of error
# after 150 s. A constant star-tracker bias would be seen only at its onset (the residuals use
# the tracker through the kinematics, i.e. its derivative), a drift lasts.
# Everything else (duration, inputs, noise and where its numbers come from) is nominal.yaml's.
description: Skewed-gyro spacecraft, star tracker x drift 5e-6 /s from 150 s.
duration: 300.0
rate_hz: 10.0
seed: 14
initial: {wx: 0.0, wy: 0.0, wz: 0.0}
inputs:
  ux: {profile: sine, amplitude: 1.0e-3, period_s: 120.0, phase: 1.5707963267948966}
  uy: {profile: sine, amplitude: 1.5e-3, period_s: 90.0, phase: 1.5707963267948966}
  uz: {profile: sine, amplitude: 2.0e-3, period_s: 150.0, phase: 1.5707963267948966}
noise: {g1: 4.6e-6, g2: 4.6e-6, g3: 4.6e-6, g4: 4.6e-6, q_x: 6.0e-6, q_y: 6.0e-6, q_z: 3.6e-5}
faults:
  - {fault: f_stx, type: drift, start: 150.0, magnitude: 5.0e-6}
