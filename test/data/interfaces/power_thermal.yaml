# Interface of test/data/models/power_thermal.yaml (test data; format: docs/interface-format.md).
name: power_thermal
model: power_thermal
description: Battery thermistor, heater power telemetry, battery voltage and current, commands.
streams:
  battery_temp:
    topic: /battery/temperature
    type: sensor_msgs/msg/Temperature
    rate_hz: 2.0
    frame_id: battery
    fields:
      y_T: {path: temperature, unit: K, range: [200.0, 350.0]}
  heater:
    topic: /heater/power
    type: std_msgs/msg/Float64
    rate_hz: 2.0
    stamp: receipt
    fields:
      y_P: {path: data, unit: W, range: [-1.0, 20.0]}
  battery:
    topic: /battery/electrical
    type: geometry_msgs/msg/Vector3Stamped
    rate_hz: 2.0
    frame_id: battery
    fields:
      y_V: {path: vector.x, unit: V, range: [0.0, 40.0]}
      y_I: {path: vector.y, unit: A, range: [-20.0, 20.0]}
  commands:
    topic: /power/commands
    type: std_msgs/msg/Float64MultiArray
    rate_hz: 2.0
    stamp: receipt
    fields:
      u_h: {path: "data[0]", unit: "1", range: [-2.0, 2.0]}
      I_load: {path: "data[1]", unit: A, range: [-20.0, 20.0]}
components:
  thermistor: {fault: f_T, signal: y_T, fault_types: [bias, drift, step]}
  heater_tm: {fault: f_P, signal: y_P, fault_types: [bias, drift, step]}
  current_sensor: {fault: f_I, signal: y_I, fault_types: [bias, drift, step]}
  voltage_sensor: {fault: f_V, signal: y_V, fault_types: [bias, drift, step]}
