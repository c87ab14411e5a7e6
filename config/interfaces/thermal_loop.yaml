# Online interface of the third packaged example (config/models/thermal_loop.yaml): three
# thermistors at 1 Hz, the heater line's telemetry at 10 Hz and the thermal controller's duty
# demand at 10 Hz. Format: docs/interface-format.md; the example end to end: docs/examples.md.
# Chosen to exercise what the other two interfaces do not: two stream rates (the FDI holds a
# 1 Hz thermistor between its samples, docs/residuals.md), sensor_msgs/Temperature in degrees
# Celsius, and sensor_msgs/BatteryState (beyond the first 13 message types: written and read
# by the generic schema-driven CDR codec) reused as DC-line telemetry: ROS 2 has no standard
# power-line message, and BatteryState's voltage/current pair is what a PCDU channel reports.
name: thermal_loop
model: thermal_loop
description: >
  Plate thermistors A and B and the radiator thermistor as sensor_msgs/Temperature (degC,
  1 Hz), the heater line (bus voltage at the switch, heater current) as
  sensor_msgs/BatteryState (10 Hz), the controller's heater duty demand as
  geometry_msgs/Vector3Stamped (x; 10 Hz).
streams:
  plate_a:
    topic: /thermal/plate_a
    type: sensor_msgs/msg/Temperature
    rate_hz: 1.0                        # housekeeping thermistors are typically sampled at 1 Hz
    frame_id: payload_plate
    constants: {variance: 4.0e-4}       # (0.02 K)^2, the thermistor channel's noise
    fields:                             # range: the thermistor's calibrated span
      y_Ta: {path: temperature, unit: degC, range: [-80.0, 120.0]}
  plate_b:
    topic: /thermal/plate_b
    type: sensor_msgs/msg/Temperature
    rate_hz: 1.0
    frame_id: payload_plate
    constants: {variance: 4.0e-4}
    fields:
      y_Tb: {path: temperature, unit: degC, range: [-80.0, 120.0]}
  radiator:
    topic: /thermal/radiator
    type: sensor_msgs/msg/Temperature
    rate_hz: 1.0
    frame_id: radiator
    constants: {variance: 2.5e-3}       # (0.05 K)^2: a longer harness, a noisier channel
    fields:
      y_Tr: {path: temperature, unit: degC, range: [-120.0, 120.0]}
  heater_line:
    topic: /thermal/heater_line
    type: sensor_msgs/msg/BatteryState
    rate_hz: 10.0                       # the PCDU's current sensors run at 10 Hz
    frame_id: heater_h1
    constants:
      present: 1                        # bool
      power_supply_status: 2            # POWER_SUPPLY_STATUS_DISCHARGING: the line delivers power
    fields:
      V_bus: {path: voltage, unit: V, range: [20.0, 36.0]}
      y_I: {path: current, unit: A, range: [-1.0, 2.0]}
  heater_cmd:
    topic: /thermal/heater_cmd
    type: geometry_msgs/msg/Vector3Stamped
    rate_hz: 10.0                       # the thermal controller's output rate
    frame_id: payload_plate
    fields:                             # x: heater H1's duty demand (before saturation)
      u_d: {path: vector.x, unit: "1", range: [-5.0, 5.0]}
components:
  # Sensors: every shape the model-driven simulator injects (docs/simulator.md).
  thermistor_a: {fault: f_Ta, signal: y_Ta, hardware_id: th_plate_a,
                 fault_types: [bias, drift, step, intermittent, scale, stuck, saturation, noise, dropout]}
  thermistor_b: {fault: f_Tb, signal: y_Tb, hardware_id: th_plate_b,
                 fault_types: [bias, drift, step, intermittent, scale, stuck, saturation, noise, dropout]}
  thermistor_r: {fault: f_Tr, signal: y_Tr, hardware_id: th_radiator,
                 fault_types: [bias, drift, step, intermittent, scale, stuck, saturation, noise, dropout]}
  current_sensor: {fault: f_I, signal: y_I, hardware_id: pcdu_ch7_current,
                   fault_types: [bias, drift, step, intermittent, scale, stuck, saturation, noise, dropout]}
  # The heater foil's delamination: a process fault (heat lost before the plate), no signal of
  # its own, so no sensor hypothesis is made for it (docs/interface-format.md).
  heater: {fault: f_h, hardware_id: heater_h1, fault_types: [step, drift]}
