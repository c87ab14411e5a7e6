# The seed paper's deep-space probe (Liu et al., Control Theory & Applications 36(12), 2019,
# section 3): gyros, UV sensor, attitude estimator, PID controller, Euler dynamics with reaction
# wheel momentum, small-angle kinematics about a frame rotating at w0, and the wheels.
# Format: docs/model-format.md. The paper gives no numbers; the parameters below are plausible
# values for a ~1 t probe (each line says where it comes from). They are the ONE place the
# physical and flight-software constants live: the simulator (config/sim.yaml) reads them here.
name: deep_space_probe
description: >
  Three-axis stabilised deep-space probe with three single-axis gyros, a two-axis UV (sun/planet)
  sensor and three reaction wheels, as in the seed paper.
parameters:
  Ix: 1200.0        # kg*m^2, body inertia about x: ~1 t probe, 2-3 m across
  Iy: 1000.0        # kg*m^2, body inertia about y
  Iz: 800.0         # kg*m^2, body inertia about z (distinct values keep the gyroscopic terms)
  w0: 0.0011        # rad/s, rate of the reference frame (a ~95 min orbit about the target body)
  J1: 0.05          # kg*m^2, wheel 1 rotor inertia (typical 10-50 N*m*s wheels: 0.01-0.1)
  J2: 0.05          # kg*m^2, wheel 2 rotor inertia
  J3: 0.05          # kg*m^2, wheel 3 rotor inertia
  K_phi: 0.05       # 1/s, estimator roll gain (time constant 20 s against UV noise)
  K_theta: 0.05     # 1/s, estimator pitch gain
  K_psi: 0.002      # 1/s, estimator yaw (gyrocompassing) gain, slow: yaw seen only through roll
  KPx: -3.6         # N*m/rad, roll P gain: Ix*wn^2 with wn = 0.055 rad/s
  KPy: -3.0         # N*m/rad, pitch P gain: Iy*wn^2
  KPz: -2.4         # N*m/rad, yaw P gain: Iz*wn^2
  KIx: -0.02        # N*m/(rad*s), roll I gain: KP*wn/10
  KIy: -0.0165      # N*m/(rad*s), pitch I gain
  KIz: -0.0132      # N*m/(rad*s), yaw I gain
  KDx: -92.0        # N*m*s/rad, roll D gain: 2*zeta*wn*Ix with zeta = 0.7
  KDy: -77.0        # N*m*s/rad, pitch D gain
  KDz: -61.6        # N*m*s/rad, yaw D gain
signals:
  unknown: [wx, wy, wz, phi, theta, psi, hx, hy, hz,
            phi_hat, theta_hat, psi_hat, eta_x, eta_y, eta_z]
  measured: [g1, g2, g3, phi_u, theta_u, varpi1, varpi2, varpi3]
  inputs: [ux, uy, uz]
faults: [f1, f2, f3, f_phi, f_theta, f_w1, f_w2, f_w3]
levels:
  # Paper section 3. Component level (self-test) is not modelled; the method covers 2-4.
  assembly: [gyro, uv, wheels]                           # each kind of unit on its own
  subsystem: [gyro, uv, kinematics]                      # measurement subsystem: gyro + UV
  system: [gyro, uv, kinematics, dynamics, wheels]       # sensors and actuators jointly
  # 'full' is built in: every equation, adding the estimator and controller C6-C11.
default_level: system
equations:
  # Gyro model (rad/s)
  - {id: C1, group: gyro, lhs: g1, expr: "g1 = wx + f1"}
  - {id: C2, group: gyro, lhs: g2, expr: "g2 = wy + f2"}
  - {id: C3, group: gyro, lhs: g3, expr: "g3 = wz + f3"}
  # UV sensor model (rad); the paper also writes the outputs phi_h, theta_h
  - {id: C4, group: uv, lhs: phi_u, expr: "phi_u = phi + f_phi"}
  - {id: C5, group: uv, lhs: theta_u, expr: "theta_u = theta + f_theta"}
  # Attitude determination (onboard estimator)
  - {id: C6, group: estimator, lhs: phi_hat,
     expr: "der(phi_hat) = w0*psi_hat + g1 + K_phi*(phi_u - phi_hat)"}
  - {id: C7, group: estimator, lhs: theta_hat,
     expr: "der(theta_hat) = w0 + g2 + K_theta*(theta_u - theta_hat)"}
  - {id: C8, group: estimator, lhs: psi_hat,
     expr: "der(psi_hat) = -w0*phi_hat + g3 + K_psi*(phi_u - phi_hat)"}
  # PID controller (N*m); KI/s becomes the auxiliary integrator states eta (C9a-C11a)
  - {id: C9, group: controller, lhs: ux, expr: "ux = KPx*phi_hat + KIx*eta_x + KDx*g1"}
  - {id: C10, group: controller, lhs: uy, expr: "uy = KPy*theta_hat + KIy*eta_y + KDy*g2"}
  - {id: C11, group: controller, lhs: uz, expr: "uz = KPz*psi_hat + KIz*eta_z + KDz*g3"}
  - {id: C9a, group: controller, lhs: eta_x, expr: "der(eta_x) = phi_hat"}
  - {id: C10a, group: controller, lhs: eta_y, expr: "der(eta_y) = theta_hat"}
  - {id: C11a, group: controller, lhs: eta_z, expr: "der(eta_z) = psi_hat"}
  # Euler dynamics with wheel momentum (N*m)
  - {id: C12, group: dynamics, lhs: wx, expr: "Ix*der(wx) + (Iz - Iy)*wy*wz = -der(hx)"}
  - {id: C13, group: dynamics, lhs: wy, expr: "Iy*der(wy) + (Ix - Iz)*wz*wx = -der(hy)"}
  - {id: C14, group: dynamics, lhs: wz, expr: "Iz*der(wz) + (Iy - Ix)*wx*wy = -der(hz)"}
  # Kinematics, small angles (rad/s)
  - {id: C15, group: kinematics, lhs: phi, expr: "der(phi) = wx + w0*psi"}
  - {id: C16, group: kinematics, lhs: theta, expr: "der(theta) = wy + w0"}
  - {id: C17, group: kinematics, lhs: psi, expr: "der(psi) = wz - w0*phi"}
  # Reaction wheels: speed (rad/s), momentum (N*m*s)
  - {id: C18, group: wheels, lhs: varpi1, expr: "J1*der(varpi1) = -ux + f_w1"}
  - {id: C19, group: wheels, lhs: varpi2, expr: "J2*der(varpi2) = -uy + f_w2"}
  - {id: C20, group: wheels, lhs: varpi3, expr: "J3*der(varpi3) = -uz + f_w3"}
  - {id: C21, group: wheels, lhs: hx, expr: "hx = J1*varpi1"}
  - {id: C22, group: wheels, lhs: hy, expr: "hy = J2*varpi2"}
  - {id: C23, group: wheels, lhs: hz, expr: "hz = J3*varpi3"}
