# A spacecraft electrical power subsystem, written from docs/model-format.md alone (issue 22):
# battery state of charge and thermal dynamics, two solar-array strings, load and battery
# currents, the bus voltage and a battery heater. It is the model whose structural residuals and
# strong selection made sympy run for tens of minutes (rational terms: constant-power loads
# I = P/V, a heater P = u*V^2/R, a temperature-dependent internal resistance), and it is used by
# test/core/test_budget.py and bench/bench_budgets.py to check the time budgets of docs/residuals.md.
# Numbers are plausible for a ~1 kW, 28 V bus, not a particular spacecraft's.
name: power_subsystem
description: >
  28 V regulated-by-battery bus: Li-ion battery (state of charge, open-circuit voltage, internal
  resistance rising as the battery cools, lumped thermal mass with a heater), two solar-array
  strings, a constant-power load and a heater on the bus.
parameters:
  Q: 180000.0      # A*s, battery capacity (50 A*h)
  V0: 24.0         # V, open-circuit voltage at SOC = 0
  kv: 8.0          # V, open-circuit voltage rise from SOC 0 to 1
  R0: 0.05         # ohm, internal resistance at T_ref
  kR: 2.0          # ohm*K, temperature sensitivity of the internal resistance
  T_ref: 293.0     # K, reference temperature
  C_th: 20000.0    # J/K, battery thermal mass
  R_th: 2.0        # K/W, battery-to-structure thermal resistance
  T_env: 283.0     # K, structure temperature
  I_sc: 8.0        # A, string short-circuit current at full sun
  R_sh: 100.0      # ohm, string shunt resistance
  R_h: 40.0        # ohm, heater resistance
signals:
  unknown: [SOC, V_oc, R_int, V_bus, I_bat, I_sa, I_s1, I_s2, I_load, I_heat, P_heat, T_bat,
            P_sa]
  measured: [y_V, y_Ibat, y_Is1, y_Is2, y_Iload, y_Ih, y_T, y_P]
  inputs: [P_load, u_h, G]
faults: [f_V, f_Ibat, f_Is1, f_Is2, f_Iload, f_Ih, f_T, f_P, f_str1, f_R, f_load, f_heat]
equations:
  # battery electrical (discharge current positive)
  - {id: B1, group: battery, lhs: SOC, expr: "Q*der(SOC) = -I_bat"}
  - {id: B2, group: battery, lhs: V_oc, expr: "V_oc = V0 + kv*SOC"}
  - {id: B3, group: battery, lhs: R_int, expr: "R_int = R0 + kR/T_bat - kR/T_ref + f_R"}
  - {id: B4, group: battery, lhs: V_bus, expr: "V_bus = V_oc - R_int*I_bat"}
  # battery thermal: Joule heat + heater - conduction to the structure
  - {id: B5, group: thermal, lhs: T_bat,
     expr: "C_th*der(T_bat) = R_int*I_bat**2 + P_heat - (T_bat - T_env)/R_th"}
  - {id: H1, group: thermal, lhs: P_heat, expr: "P_heat = u_h*V_bus**2/R_h*(1 - f_heat)"}
  - {id: H2, group: thermal, lhs: I_heat, expr: "I_heat = P_heat/V_bus"}
  # solar array: two strings, irradiance G (fraction of full sun); a lost string is f_str1
  - {id: A1, group: array, lhs: I_s1, expr: "I_s1 = G*I_sc - V_bus/R_sh - f_str1"}
  - {id: A2, group: array, lhs: I_s2, expr: "I_s2 = G*I_sc - V_bus/R_sh"}
  - {id: A3, group: array, lhs: I_sa, expr: "I_sa = I_s1 + I_s2"}
  - {id: A4, group: array, lhs: P_sa, expr: "P_sa = V_bus*I_sa"}
  # bus: constant-power load and Kirchhoff's current law
  - {id: L1, group: bus, lhs: I_load, expr: "I_load = (P_load + f_load)/V_bus"}
  - {id: L2, group: bus, lhs: I_bat, expr: "I_bat = I_load + I_heat - I_sa"}
  # sensors
  - {id: S1, group: sensor, lhs: y_V, expr: "y_V = V_bus + f_V"}
  - {id: S2, group: sensor, lhs: y_Ibat, expr: "y_Ibat = I_bat + f_Ibat"}
  - {id: S3, group: sensor, lhs: y_Is1, expr: "y_Is1 = I_s1 + f_Is1"}
  - {id: S4, group: sensor, lhs: y_Is2, expr: "y_Is2 = I_s2 + f_Is2"}
  - {id: S5, group: sensor, lhs: y_Iload, expr: "y_Iload = I_load + f_Iload"}
  - {id: S6, group: sensor, lhs: y_Ih, expr: "y_Ih = I_heat + f_Ih"}
  - {id: S7, group: sensor, lhs: y_T, expr: "y_T = T_bat + f_T"}
  - {id: S8, group: sensor, lhs: y_P, expr: "y_P = P_sa + f_P"}
