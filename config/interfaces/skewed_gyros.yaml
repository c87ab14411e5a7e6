# Online interface of the second packaged example (config/models/skewed_gyros.yaml): four
# skewed gyros on one bus topic, a star tracker, and the controller's torque commands.
# Format: docs/interface-format.md; the example end to end: docs/examples.md.
# Chosen to exercise what the probe's interface does not: a header-less array message (the
# gyro bus, stamped on receipt), a quaternion message and a wrench message.
name: skewed_gyros
model: skewed_gyros
description: >
  Four single-axis gyros of a skewed (pyramid) IRU published together as one
  std_msgs/Float64MultiArray by the IRU's bus driver, a star tracker's attitude quaternion
  (geometry_msgs/QuaternionStamped) and the controller's torque commands
  (geometry_msgs/WrenchStamped).
streams:
  gyro_bus:
    topic: /gyro_bus
    type: std_msgs/msg/Float64MultiArray
    rate_hz: 10.0                       # IRU output rate; the probe's gyros run at 10 Hz too
    stamp: receipt                      # header-less type: stamped when the sample arrives
    fields:                             # data[i] = gyro i+1 in the model's azimuth order
      # range: the IRU's measurement range (+-1 rad/s ~ 57 deg/s, beyond any slew of a
      # 400 kg*m^2 body on 0.2 N*m actuators); rail: the fine-pointing full scale, as the probe's
      g1: {path: "data[0]", unit: rad/s, range: [-1.0, 1.0], monitor: {rail: 0.02}}
      g2: {path: "data[1]", unit: rad/s, range: [-1.0, 1.0], monitor: {rail: 0.02}}
      g3: {path: "data[2]", unit: rad/s, range: [-1.0, 1.0], monitor: {rail: 0.02}}
      g4: {path: "data[3]", unit: rad/s, range: [-1.0, 1.0], monitor: {rail: 0.02}}
  star_tracker:
    topic: /star_tracker
    type: geometry_msgs/msg/QuaternionStamped
    rate_hz: 10.0                       # star trackers report at 1-10 Hz; 10 keeps one eval clock
    frame_id: star_tracker
    constants:                          # small-angle example: the scalar part is ~1 and not a
      quaternion.w: 1.0                 # model signal; the simulator writes it as 1
    fields:                             # a unit quaternion's components lie in [-1, 1]
      q_x: {path: quaternion.x, unit: "1", range: [-1.0, 1.0]}
      q_y: {path: quaternion.y, unit: "1", range: [-1.0, 1.0]}
      q_z: {path: quaternion.z, unit: "1", range: [-1.0, 1.0]}
  torque_cmd:
    topic: /torque_cmd
    type: geometry_msgs/msg/WrenchStamped
    rate_hz: 10.0
    frame_id: body
    fields:                             # 5x a 0.2 N*m actuator torque limit, as the probe's
      ux: {path: wrench.torque.x, unit: N*m, range: [-1.0, 1.0]}
      uy: {path: wrench.torque.y, unit: N*m, range: [-1.0, 1.0]}
      uz: {path: wrench.torque.z, unit: N*m, range: [-1.0, 1.0]}
components:
  # fault_types: the shapes the model-driven simulator injects on these fault symbols
  # (docs/simulator.md); stuck, saturation, noise and dropout are the probe simulator's only.
  # Gyros: hardware ids name the IRU channel (one box, four channels).
  gyro_a: {fault: f_g1, signal: g1, hardware_id: iru_ch1,
           fault_types: [bias, drift, step, intermittent, scale]}
  gyro_b: {fault: f_g2, signal: g2, hardware_id: iru_ch2,
           fault_types: [bias, drift, step, intermittent, scale]}
  gyro_c: {fault: f_g3, signal: g3, hardware_id: iru_ch3,
           fault_types: [bias, drift, step, intermittent, scale]}
  gyro_d: {fault: f_g4, signal: g4, hardware_id: iru_ch4,
           fault_types: [bias, drift, step, intermittent, scale]}
  # Star tracker: one component per output axis (the model has one fault per axis).
  st_x: {fault: f_stx, signal: q_x, hardware_id: star_tracker,
         fault_types: [bias, drift, step, intermittent, scale]}
  st_y: {fault: f_sty, signal: q_y, hardware_id: star_tracker,
         fault_types: [bias, drift, step, intermittent, scale]}
  st_z: {fault: f_stz, signal: q_z, hardware_id: star_tracker,
         fault_types: [bias, drift, step, intermittent, scale]}
  # Actuators: the fault is a torque error (applied = commanded + f_a); the channel carrying
  # it is the command (the only signal the actuator has in this model). No 'scale': the
  # model-driven simulator scales measurement equations only (docs/simulator.md).
  act_x: {fault: f_ax, signal: ux, hardware_id: actuator_x,
          fault_types: [bias, drift, step, intermittent]}
  act_y: {fault: f_ay, signal: uy, hardware_id: actuator_y,
          fault_types: [bias, drift, step, intermittent]}
  act_z: {fault: f_az, signal: uz, hardware_id: actuator_z,
          fault_types: [bias, drift, step, intermittent]}
