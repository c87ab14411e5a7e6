# The power model's ROS 2 side: the pack on sensor_msgs/msg/BatteryState (float32 fields and a
# float32[] cell_voltage sequence), the load command header-less on std_msgs/msg/Float32.
name: power
model: power
streams:
  battery:
    topic: /eps/battery
    type: sensor_msgs/msg/BatteryState
    rate_hz: 1.0
    frame_id: battery
    constants:
      design_capacity: 20.0
      power_supply_technology: 2     # POWER_SUPPLY_TECHNOLOGY_LION (a uint8 field)
      present: 1                     # a bool field
    fields:
      y_V: {path: voltage, unit: V, range: [0.0, 20.0]}
      y_I: {path: current, unit: A}
      y_Q: {path: charge, unit: Ah}
      y_P: {path: percentage, unit: "1"}
      y_T: {path: temperature, unit: degC}
      y_c1: {path: "cell_voltage[0]", unit: V}
      y_c2: {path: "cell_voltage[1]", unit: V}
      y_c3: {path: "cell_voltage[2]", unit: V}
  load:
    topic: /eps/load_current
    type: std_msgs/msg/Float32
    fields:
      i_load: {path: data, unit: A}
components:
  pack_voltage_sensor: {fault: f_V, signal: y_V, fault_types: [bias]}
  current_sensor: {fault: f_I, signal: y_I, fault_types: [bias, drift]}
  cell2: {fault: f_c2, signal: y_c2, fault_types: [step]}
  thermistor: {fault: f_T, signal: y_T, fault_types: [bias]}
