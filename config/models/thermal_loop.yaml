# Third packaged example (issue 22, item 9): a payload thermal control loop, neither attitude
# sensing nor electrical power. A detector plate (thermal mass) is warmed by a PWM-driven foil
# heater and cooled through a thermal strap to a radiator that rejects heat to space by
# radiation. Chosen to need what the other two examples do not:
#   * an integrated temperature state      C_p*der(T_p) = ...                     (N1)
#   * an algebraic loop                    the radiator node has no thermal mass: its
#                                          temperature and the radiated power define each
#                                          other (N2 <-> N3, radiation ~ T^4)
#   * a lookup table                       the heater element's conductance against
#                                          temperature (nickel alloy, datasheet points) (H2)
#   * a non-smooth function                the duty demand saturated to [0, 1]        (H1)
#   * two stream rates                     thermistors at 1 Hz, heater line at 10 Hz
#   * message types beyond the first 13    sensor_msgs/BatteryState for the heater line
#                                          telemetry (config/interfaces/thermal_loop.yaml)
#   * a process fault                      heater foil delamination: heat that no longer
#                                          reaches the plate, no sensor of its own     (f_h)
# Format: docs/model-format.md; the example end to end: docs/examples.md.
#
# Numbers: plausible for a small instrument, not a particular spacecraft's; each line says
# where it comes from. They are the ONE place the physical constants live.
name: thermal_loop
description: >
  Payload detector plate with a PWM foil heater (duty demand saturated to [0, 1], nickel element
  conductance from a table), a thermal strap to a mass-less radiator node radiating to deep
  space (an algebraic loop), two plate thermistors and a radiator thermistor at 1 Hz, and the
  heater line's current at 10 Hz.
parameters:
  C_p: 900.0        # J/K, plate thermal capacity: ~1 kg aluminium (900 J/(kg K)) with the detector
  G_s: 1.0          # W/K, conductance of the plate-to-radiator strap (a flexible copper strap)
  k_rad: 1.93e-9    # W/K^4, eps*sigma*A of the radiator: 0.85 * 5.670374e-8 * 0.04 m^2
  P_el: 4.0         # W, detector and front-end electronics dissipation on the plate (constant)
  T0: 273.15        # K, 0 degC: the thermistors report degrees Celsius (sensor_msgs/Temperature)
signals:
  unknown: [D, G_h, I_h, P_h, T_p, T_r, Q_r]
  measured: [y_Ta, y_Tb, y_Tr, y_I]
  inputs: [u_d, V_bus]
faults: [f_Ta, f_Tb, f_Tr, f_I, f_h]
levels:
  plate: [sensor, heater, plate]                     # without the radiator node (no loop)
  system: [sensor, heater, plate, radiator]          # everything; equals 'full' here
default_level: system
equations:
  # Heater (PWM foil heater on the plate, fed from the bus through a switch of the PCDU).
  # The controller's duty demand u_d is saturated to the physical duty D in [0, 1].
  - {id: H1, group: heater, lhs: D, expr: "D = clip(u_d, 0, 1)"}
  # Element conductance, S (1/ohm), against the plate temperature: a nickel-alloy foil (TCR
  # ~0.004/K) of 40.6, 45.0, 49.7, 54.8, 60.2, 66.0 ohm at -50 ... +75 degC (datasheet points,
  # linear interpolation, held outside). A conductance, not a resistance: the current is then a
  # product, and no residual divides by a signal (docs/residuals.md: a signal-dependent
  # denominator is multiplied out and makes the current sensor's fault response modulated).
  - id: H2
    group: heater
    lhs: G_h
    expr: "G_h = table(T_p, [223.15, 248.15, 273.15, 298.15, 323.15, 348.15], [0.024631, 0.022222, 0.020121, 0.018248, 0.016611, 0.015152])"
  # Line current averaged over the PWM period, A, and the heater power, W.
  - {id: H3, group: heater, lhs: I_h, expr: "I_h = V_bus*D*G_h"}
  - {id: H4, group: heater, lhs: P_h, expr: "P_h = V_bus*I_h"}
  # Plate heat balance, W: heater (less what a delaminated foil loses, f_h >= 0) and the
  # electronics, minus the heat conducted through the strap.
  - {id: N1, group: plate, lhs: T_p, expr: "C_p*der(T_p) = P_h + P_el - G_s*(T_p - T_r) - f_h"}
  # Radiator node without thermal mass: the strap brings exactly what it radiates (N2), and
  # it radiates ~T^4 (N3; deep space at ~3 K neglected). T_r and Q_r define each other: an
  # algebraic loop, solved by Newton in the simulator.
  - {id: N2, group: radiator, lhs: T_r, expr: "T_r = T_p - Q_r/G_s"}
  - {id: N3, group: radiator, lhs: Q_r, expr: "Q_r = k_rad*T_r**4"}
  # Thermistors (degC, 1 Hz), two on the plate (redundant), one on the radiator; the heater
  # line's current sensor (A, 10 Hz).
  - {id: S1, group: sensor, lhs: y_Ta, expr: "y_Ta = T_p - T0 + f_Ta"}
  - {id: S2, group: sensor, lhs: y_Tb, expr: "y_Tb = T_p - T0 + f_Tb"}
  - {id: S3, group: radiator, lhs: y_Tr, expr: "y_Tr = T_r - T0 + f_Tr"}
  - {id: S4, group: sensor, lhs: y_I, expr: "y_I = I_h + f_I"}
