# A small battery power and thermal subsystem written with the model language's non-smooth
# functions (docs/model-format.md, "Non-smooth functions and lookup tables"): a saturated heater
# command (clip), a nonlinear strap conductance (abs), a discharge-current limit (min) and the
# battery's open-circuit voltage curve (table). Test data for test/test_model_functions_e2e.py:
# analyze (every mode), simulate, residuals and calibrate on it; not a packaged example.
name: power_thermal
description: Battery thermal node with a heater, a current-limited discharge and an OCV table.
parameters:
  C: 300.0          # J/K, battery thermal mass
  G: 1.0            # W/K, conductance of the battery strap to the panel
  k_r: 0.002        # W/K^2, the strap's temperature-dependent part (sign-preserving)
  T_env: 283.0      # K, panel temperature
  P_max: 10.0       # W, heater power at full command
  I_max: 4.0        # A, discharge limit of the power conditioning unit
  Q: 36000.0        # A*s, battery capacity (10 Ah)
  R: 0.05           # ohm, battery internal resistance
signals:
  unknown: [T, P_h, I_b, soc, V]
  measured: [y_T, y_P, y_I, y_V]
  inputs: [u_h, I_load]
faults: [f_T, f_P, f_I, f_V]
levels:
  thermal: [thermal]
  power: [power]
default_level: full
equations:
  - {id: E1, group: thermal, lhs: y_T, expr: "y_T = T + f_T"}
  - {id: E2, group: thermal, lhs: P_h, expr: "P_h = P_max*clip(u_h, 0, 1)"}
  - {id: E3, group: thermal, lhs: T,
     expr: "C*der(T) = P_h - G*(T - T_env) - k_r*abs(T - T_env)*(T - T_env)"}
  - {id: E4, group: thermal, lhs: y_P, expr: "y_P = P_h + f_P"}
  - {id: E5, group: power, lhs: I_b, expr: "I_b = min(I_load, I_max)"}
  - {id: E6, group: power, lhs: y_I, expr: "y_I = I_b + f_I"}
  - {id: E7, group: power, lhs: soc, expr: "Q*der(soc) = -I_b"}
  - {id: E8, group: power, lhs: V,
     expr: "V = table(soc, [0, 0.2, 0.5, 0.8, 1], [24.0, 26.5, 27.5, 28.5, 29.4]) - R*I_b"}
  - {id: E9, group: power, lhs: y_V, expr: "y_V = V + f_V"}
