# A small power subsystem for the generic message-type tests (test/scenarios/test_scenarios_power_bus.py): a
# 3-cell battery pack reported on sensor_msgs/msg/BatteryState (voltage, current, charge,
# percentage, temperature, cell_voltage[i]) and a load-current command on std_msgs/msg/Float32.
# Numbers are plausible, not a particular spacecraft's.
name: power
description: >
  Three-cell Li-ion pack (20 Ah) feeding a commanded load: charge by coulomb counting, cell
  voltage from an affine open-circuit curve minus the ohmic drop, pack temperature from ohmic
  heating against a radiator.
parameters:
  Cap: 20.0        # Ah, pack capacity
  V0: 3.4          # V, cell open-circuit voltage at empty
  kv: 0.8          # V, open-circuit rise from empty to full
  R: 0.02          # ohm, cell internal resistance
  Cth: 4000.0      # J/K, pack heat capacity
  hth: 2.0         # W/K, conductance to the radiator
  Tenv: 10.0       # degC, radiator temperature
signals:
  unknown: [q, v_cell, Tb]
  measured: [y_V, y_I, y_Q, y_P, y_T, y_c1, y_c2, y_c3]
  inputs: [i_load]
faults: [f_V, f_I, f_c2, f_T]
equations:
  - {id: B1, group: battery, lhs: q, expr: "3600*der(q) = -i_load"}
  - {id: B2, group: battery, lhs: v_cell, expr: "v_cell = V0 + kv*q/Cap - R*i_load"}
  - {id: B3, group: thermal, lhs: Tb, expr: "Cth*der(Tb) = 3*R*i_load*i_load - hth*(Tb - Tenv)"}
  - {id: M1, group: sensors, lhs: y_V, expr: "y_V = 3*v_cell + f_V"}
  - {id: M2, group: sensors, lhs: y_I, expr: "y_I = -i_load + f_I"}
  - {id: M3, group: sensors, lhs: y_Q, expr: "y_Q = q"}
  - {id: M4, group: sensors, lhs: y_P, expr: "y_P = q/Cap"}
  - {id: M5, group: sensors, lhs: y_T, expr: "y_T = Tb + f_T"}
  - {id: M6, group: sensors, lhs: y_c1, expr: "y_c1 = v_cell"}
  - {id: M7, group: sensors, lhs: y_c2, expr: "y_c2 = v_cell + f_c2"}
  - {id: M8, group: sensors, lhs: y_c3, expr: "y_c3 = v_cell"}
