# Nominal run of the second packaged example (config/models/skewed_gyros.yaml): no fault, 300 s.
# Model-driven simulator format: docs/simulator.md, "Model scenario files". The other files of
# this folder are this one plus one fault; the numbers below are shared by all of them (keep
# them equal: docs/examples.md, "Scenarios", says where each comes from).
#
# Open loop (the model has no controller): slow zero-mean torque profiles of 1-2 mN*m (attitude
# hold against small disturbances), started as cosines so the body rates are zero-mean sines
# and the attitude stays within ~1e-3 rad (small-angle model).
# Noise, white per 10 Hz sample:
#   gyros g1..g4: 4.6e-6 rad/s = ARW 0.005 deg/sqrt(h) (1.45e-6 rad/sqrt(s)) * sqrt(10 Hz), a
#     tactical/navigation FOG channel (e.g. a 4-axis FOG IRU of the Astrix 120 class);
#   star tracker q_x, q_y: 6e-6 (quaternion vector part = angle/2): 2.5 arcsec (1.2e-5 rad)
#     cross-boresight; q_z: 3.6e-5, 15 arcsec (7.3e-5 rad) about the boresight (z): a modern
#     star tracker's 1-sigma noise at 10 Hz, roll ~6x worse than cross-boresight.
# The commands are published noise-free (they are what the controller sent).
description: Skewed-gyro spacecraft, open-loop attitude hold, no fault.
duration: 300.0
rate_hz: 10.0
seed: 1
initial: {wx: 0.0, wy: 0.0, wz: 0.0}
inputs:
  ux: {profile: sine, amplitude: 1.0e-3, period_s: 120.0, phase: 1.5707963267948966}
  uy: {profile: sine, amplitude: 1.5e-3, period_s: 90.0, phase: 1.5707963267948966}
  uz: {profile: sine, amplitude: 2.0e-3, period_s: 150.0, phase: 1.5707963267948966}
noise: {g1: 4.6e-6, g2: 4.6e-6, g3: 4.6e-6, g4: 4.6e-6, q_x: 6.0e-6, q_y: 6.0e-6, q_z: 3.6e-5}
faults: []
