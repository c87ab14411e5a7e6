# Nominal run of the third packaged example (config/models/thermal_loop.yaml). The fault cases
# share everything but their `faults:` and seed. Where the numbers come from:
#   * duty demand: the controller's output around the 55 % that holds the plate at ~20 degC,
#     swinging +-60 % over 400 s (a set-point change cycle), so the saturation at 0 and 1 acts
#     in every cycle; sample-and-hold (a digital command);
#   * bus voltage: 28 V with a 0.4 V swing over 170 s (battery charge/discharge, a load switching);
#   * initial plate temperature: the steady state at 55 % duty (292.96 K); T_r: the first guess
#     of the radiator loop's Newton solver (it is an algebraic variable, not a state);
#   * noise: thermistors 0.02 K (plate, 1 sigma; a 16-bit housekeeping ADC over a bridge) and
#     0.05 K (radiator), heater current 2 mA (a Hall sensor on a 2 A range).
description: "Payload thermal loop, nominal (duty cycle saturating at 0 and 1, bus ripple)."
duration: 1200.0
rate_hz: 10.0
seed: 1
initial: {T_p: 292.96, T_r: 281.0}
inputs:
  u_d: {profile: sine, amplitude: 0.6, period_s: 400.0, offset: 0.55, hold: true}
  V_bus: {profile: sine, amplitude: 0.4, period_s: 170.0, offset: 28.0}
noise: {y_Ta: 0.02, y_Tb: 0.02, y_Tr: 0.05, y_I: 0.002}
