description: Load step and a cell-2 voltage fault (test/scenarios/test_scenarios_power_bus.py)
duration: 30.0
rate_hz: 2.0
seed: 7
initial: {q: 16.0, Tb: 12.0}
inputs:
  i_load: {profile: step, t: 5.0, before: 4.0, after: 9.5}
noise: {y_V: 0.01, y_I: 0.05, y_T: 0.1}
faults:
  - {fault: f_c2, type: step, start: 20.0, magnitude: -0.15}
