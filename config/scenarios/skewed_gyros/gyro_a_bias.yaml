# Fault case of the second packaged example: gyro a (g1) bias step of 2e-5 rad/s (4.1 deg/h) from t = 150 s: a FOG bias shift
# (e.g. after a radiation event or a light-source jump), ~15x the gyro-vs-tracker residual's noise.
# Everything else (duration, inputs, noise and where its numbers come from) is nominal.yaml's.
description: Skewed-gyro spacecraft, gyro a bias 2e-5 rad/s from 150 s.
duration: 300.0
rate_hz: 10.0
seed: 11
initial: {wx: 0.0, wy: 0.0, wz: 0.0}
inputs:
  ux: {profile: sine, amplitude: 1.0e-3, period_s: 120.0, phase: 1.5707963267948966}
  uy: {profile: sine, amplitude: 1.5e-3, period_s: 90.0, phase: 1.5707963267948966}
  uz: {profile: sine, amplitude: 2.0e-3, period_s: 150.0, phase: 1.5707963267948966}
noise: {g1: 4.6e-6, g2: 4.6e-6, g3: 4.6e-6, g4: 4.6e-6, q_x: 6.0e-6, q_y: 6.0e-6, q_z: 3.6e-5}
faults:
  - {fault: f_g1, type: bias, start: 150.0, magnitude: 2.0e-5}
