# Online interface of the seed paper's deep-space probe (config/models/deep_space_probe.yaml):
# which topic and message field carries each measured and input signal, and which units can
# fail. Format: docs/interface-format.md. fdi_node, replay, calibrate, campaign, report and the
# diagnostics names all read it; the probe's simulator (spacecraft_fdi/sim/) writes these topics.
name: deep_space_probe
model: deep_space_probe
description: >
  Three single-axis gyros in one IRU (sensor_msgs/Imu), a two-axis UV sensor, three reaction
  wheel tachometers (sensor_msgs/JointState) and the controller's torque commands.
streams:
  gyro:
    topic: /gyro
    type: sensor_msgs/msg/Imu
    rate_hz: 10.0
    frame_id: body
    constants:                          # REP 145: -1 marks a field the sensor does not fill
      orientation_covariance[0]: -1.0
      linear_acceleration_covariance[0]: -1.0
    fields:                             # ranges: the IRU's measurement range; rail: full scale
      g1: {path: angular_velocity.x, unit: rad/s, range: [-1.0, 1.0], monitor: {rail: 0.02}}
      g2: {path: angular_velocity.y, unit: rad/s, range: [-1.0, 1.0], monitor: {rail: 0.02}}
      g3: {path: angular_velocity.z, unit: rad/s, range: [-1.0, 1.0], monitor: {rail: 0.02}}
  uv_sensor:
    topic: /uv_sensor
    type: geometry_msgs/msg/Vector3Stamped
    rate_hz: 10.0
    frame_id: uv_sensor
    fields:                             # a sensor head cannot report beyond +-90 deg
      phi_u: {path: vector.x, unit: rad, range: [-1.6, 1.6]}
      theta_u: {path: vector.y, unit: rad, range: [-1.6, 1.6]}
  wheels:
    topic: /wheels
    type: sensor_msgs/msg/JointState
    rate_hz: 10.0
    frame_id: body
    fields:                             # ~6700 rpm: above any small wheel's speed limit
      varpi1: {path: "velocity[wheel1]", unit: rad/s, range: [-700.0, 700.0]}
      varpi2: {path: "velocity[wheel2]", unit: rad/s, range: [-700.0, 700.0]}
      varpi3: {path: "velocity[wheel3]", unit: rad/s, range: [-700.0, 700.0]}
  torque_cmd:
    topic: /torque_cmd
    type: geometry_msgs/msg/Vector3Stamped
    rate_hz: 10.0
    frame_id: body
    fields:                             # 5x the 0.2 N*m wheel torque limit
      ux: {path: vector.x, unit: N*m, range: [-1.0, 1.0]}
      uy: {path: vector.y, unit: N*m, range: [-1.0, 1.0]}
      uz: {path: vector.z, unit: N*m, range: [-1.0, 1.0]}
components:
  gyro1: {fault: f1, signal: g1, hardware_id: gyro1,
          fault_types: [bias, drift, stuck, saturation, scale, noise, dropout]}
  gyro2: {fault: f2, signal: g2, hardware_id: gyro2,
          fault_types: [bias, drift, stuck, saturation, scale, noise, dropout]}
  gyro3: {fault: f3, signal: g3, hardware_id: gyro3,
          fault_types: [bias, drift, stuck, saturation, scale, noise, dropout]}
  uv_x: {fault: f_phi, signal: phi_u, hardware_id: uv_x,
         fault_types: [bias, drift, stuck, saturation, scale, noise, dropout]}
  uv_y: {fault: f_theta, signal: theta_u, hardware_id: uv_y,
         fault_types: [bias, drift, stuck, saturation, scale, noise, dropout]}
  wheel1: {fault: f_w1, signal: varpi1, hardware_id: wheel1,
           fault_types: [friction, bias, drift, stuck, scale, noise, dropout]}
  wheel2: {fault: f_w2, signal: varpi2, hardware_id: wheel2,
           fault_types: [friction, bias, drift, stuck, scale, noise, dropout]}
  wheel3: {fault: f_w3, signal: varpi3, hardware_id: wheel3,
           fault_types: [friction, bias, drift, stuck, scale, noise, dropout]}
