# Nominal run of test/data/models/power_thermal.yaml: the heater command sweeps through its
# saturation (clip at 0 and 1), the load through the 4 A discharge limit (min), the battery
# temperature crosses the panel's (abs), the state of charge stays on one table segment.
description: power_thermal, nominal.
duration: 600.0
rate_hz: 2.0
seed: 1
initial: {T: 280.0, soc: 0.7}
inputs:
  u_h: {profile: sine, amplitude: 0.8, period_s: 300.0, offset: 0.5}
  I_load: {profile: sine, amplitude: 2.0, period_s: 200.0, offset: 3.0}
noise: {y_T: 0.01, y_P: 0.01, y_I: 0.005, y_V: 0.002}
faults: []
