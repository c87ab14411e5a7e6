# Second packaged example (issue 14): a spacecraft with REDUNDANT rate sensing. Four single-axis
# gyros in a pyramid (skewed) configuration, a star tracker, and three torque actuators driven
# by the controller's commands. Different in shape from the probe (config/models/
# deep_space_probe.yaml): four sensors for three rates, no reaction wheel tachometers, an
# attitude sensor instead of the UV sensor, and actuator faults on the commanded torques.
# Format: docs/model-format.md; the example and its analysis: docs/examples.md.
#
# Pyramid geometry. Gyro i measures the body rate projected on its input axis
#   n_i = (sin(beta)*cos(a_i), sin(beta)*sin(a_i), cos(beta)),  a_i = 0, 90, 180, 270 deg,
# beta from the body z axis. With tan(beta)^2 = 2 (beta = 54.7356 deg, the "magic angle",
# cos(beta) = 1/sqrt(3)) the four axes sum to sum_i n_i n_i^T = (4/3) I: every body axis is seen
# with the same information, and any three of the four axes are linearly independent, so the
# body rate survives the loss of any one gyro. This is the standard 4-gyro skewed IRU layout
# (e.g. four-gyro HRG units such as SIRU); parity relations for redundant sensors: Sturza,
# "Navigation system integrity monitoring using redundant measurements", Navigation 35(4), 1988.
#
# Numbers: the example needs plausible values, not a particular spacecraft's; each line says
# where it comes from. They are the ONE place the physical constants live.
name: skewed_gyros
description: >
  Inertially pointing spacecraft with four single-axis gyros in a pyramid (skewed at 54.74 deg
  from the body z axis, azimuths 0/90/180/270 deg), a star tracker measuring the attitude
  quaternion's vector part, and three torque actuators whose applied torque is the commanded
  torque plus a fault. Rigid-body Euler dynamics with gyroscopic terms, small-angle kinematics.
parameters:
  Ix: 450.0         # kg*m^2, body inertia about x: ~600 kg spacecraft, ~2 m bus with panels
  Iy: 400.0         # kg*m^2, body inertia about y
  Iz: 300.0         # kg*m^2, body inertia about z (distinct values keep the gyroscopic terms)
  beta: 0.9553166181245093   # rad, gyro skew angle from body z: atan(sqrt(2)) = 54.7356 deg
                             # (isotropic pyramid, see above; any 0 < beta < pi/2 keeps every
                             # triad independent)
signals:
  unknown: [wx, wy, wz, phi, theta, psi]
  measured: [g1, g2, g3, g4, q_x, q_y, q_z]
  inputs: [ux, uy, uz]
faults: [f_g1, f_g2, f_g3, f_g4, f_stx, f_sty, f_stz, f_ax, f_ay, f_az]
levels:
  gyros: [gyro]                                          # the IRU on its own (parity only)
  attitude: [gyro, star_tracker, kinematics]             # measurement subsystem: IRU + tracker
  system: [gyro, star_tracker, kinematics, dynamics]     # sensors and actuators jointly
  # 'full' is built in and equals 'system' here (no onboard estimator or controller modelled).
default_level: system
equations:
  # Gyros (rad/s): projection of the body rate on each skewed input axis, plus an additive
  # fault (bias, drift, scale... as injected). Azimuth 0 deg: +x side of the pyramid.
  - {id: G1, group: gyro, lhs: g1, expr: "g1 = sin(beta)*wx + cos(beta)*wz + f_g1"}
  - {id: G2, group: gyro, lhs: g2, expr: "g2 = sin(beta)*wy + cos(beta)*wz + f_g2"}
  - {id: G3, group: gyro, lhs: g3, expr: "g3 = -sin(beta)*wx + cos(beta)*wz + f_g3"}
  - {id: G4, group: gyro, lhs: g4, expr: "g4 = -sin(beta)*wy + cos(beta)*wz + f_g4"}
  # Star tracker (dimensionless quaternion vector part, q = [sin(a/2) e, cos(a/2)]): for small
  # angles q_x = phi/2, q_y = theta/2, q_z = psi/2 (scalar part ~1, not a model signal). One
  # fault per output axis (in practice the boresight axis, here z, is the noisiest).
  - {id: S1, group: star_tracker, lhs: q_x, expr: "q_x = phi/2 + f_stx"}
  - {id: S2, group: star_tracker, lhs: q_y, expr: "q_y = theta/2 + f_sty"}
  - {id: S3, group: star_tracker, lhs: q_z, expr: "q_z = psi/2 + f_stz"}
  # Kinematics, small angles about an inertial reference (rad/s): deep-space inertial pointing,
  # no orbital-rate terms (compare the probe's C15-C17).
  - {id: K1, group: kinematics, lhs: phi, expr: "der(phi) = wx"}
  - {id: K2, group: kinematics, lhs: theta, expr: "der(theta) = wy"}
  - {id: K3, group: kinematics, lhs: psi, expr: "der(psi) = wz"}
  # Euler dynamics (N*m): applied torque = commanded torque u + actuator fault f_a (a thruster
  # or wheel-drive failure seen as a torque error; no wheel momentum state in this example).
  - {id: D1, group: dynamics, lhs: wx, expr: "Ix*der(wx) + (Iz - Iy)*wy*wz = ux + f_ax"}
  - {id: D2, group: dynamics, lhs: wy, expr: "Iy*der(wy) + (Ix - Iz)*wz*wx = uy + f_ay"}
  - {id: D3, group: dynamics, lhs: wz, expr: "Iz*der(wz) + (Iy - Ix)*wx*wy = uz + f_az"}
