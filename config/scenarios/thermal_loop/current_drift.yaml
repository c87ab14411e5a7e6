# Fault case of the third packaged example: heater current sensor drift 5e-5 A/s from 600 s
# (15 mA after 300 s, 7 sigma: a Hall-sensor offset drifting with temperature).
# Everything else (duration, inputs, noise and where the numbers come from) is nominal.yaml's.
description: "Heater current sensor drift 5e-5 A/s from 600 s."
duration: 1200.0
rate_hz: 10.0
seed: 13
initial: {T_p: 292.96, T_r: 281.0}
inputs:
  u_d: {profile: sine, amplitude: 0.6, period_s: 400.0, offset: 0.55, hold: true}
  V_bus: {profile: sine, amplitude: 0.4, period_s: 170.0, offset: 28.0}
noise: {y_Ta: 0.02, y_Tb: 0.02, y_Tr: 0.05, y_I: 0.002}
faults:
  - {fault: f_I, type: drift, start: 600.0, magnitude: 5.0e-5}
