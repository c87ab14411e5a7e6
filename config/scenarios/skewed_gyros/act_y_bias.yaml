# Fault case of the second packaged example: actuator y torque error of 5e-3 N*m from t = 150 s (2.5 % of a
# 0.2 N*m actuator): a leaking thruster valve or a wheel-drive current offset. Open loop (no
# controller in the model), so the body spins up in pitch: theta reaches 0.14 rad by 300 s,
# beyond small angles physically, but the simulator integrates the model as written.
# Everything else (duration, inputs, noise and where its numbers come from) is nominal.yaml's.
description: Skewed-gyro spacecraft, actuator y torque error 5e-3 N*m from 150 s.
duration: 300.0
rate_hz: 10.0
seed: 13
initial: {wx: 0.0, wy: 0.0, wz: 0.0}
inputs:
  ux: {profile: sine, amplitude: 1.0e-3, period_s: 120.0, phase: 1.5707963267948966}
  uy: {profile: sine, amplitude: 1.5e-3, period_s: 90.0, phase: 1.5707963267948966}
  uz: {profile: sine, amplitude: 2.0e-3, period_s: 150.0, phase: 1.5707963267948966}
noise: {g1: 4.6e-6, g2: 4.6e-6, g3: 4.6e-6, g4: 4.6e-6, q_x: 6.0e-6, q_y: 6.0e-6, q_z: 3.6e-5}
faults:
  - {fault: f_ay, type: bias, start: 150.0, magnitude: 5.0e-3}
