# Simulator configuration (SI units). Physical and flight-software constants (inertias, wheel
# inertias, w0, estimator gains K_*, PID gains KP/KI/KD) are NOT here: they are read from the
# model file below, the single place they live. Everything here is about the simulation itself:
# rates, sensors, actuator limits, initial conditions. Format: docs/simulator.md.
model: models/deep_space_probe.yaml   # relative to this file's directory (or absolute)
start_time: 0.0            # s, stamp of the first sample (0 = simulation epoch; use sim time)
rates:                     # Hz; all sensors share the same stamps when rates are equal
  gyro: 10.0               # IRU output rate, typical 4-20 Hz for attitude control loops
  uv_sensor: 10.0          # UV (sun/planet) sensor output rate, typical 1-10 Hz
  wheels: 10.0             # tachometer read-out rate
  control: 10.0            # flight-software cycle: estimator C6-C8, PID C9-C11, /torque_cmd
  truth: 10.0              # ground-truth state topics (/truth/angular_velocity, attitude, wheels)
  truth_faults: 1.0        # /truth/faults (fault schedule; onsets are exact in the scenario file)
integration_step: 0.02     # s, largest RK4 step of the plant between sample instants (5 per cycle)
wheel_torque_limit: 0.2    # N*m, small reaction wheel motor torque limit (0.1-0.2 N*m class)
wheel_gyroscopic_coupling: false  # true adds w x h to C12-C14 (exact rigid body; model omits it)
disturbance_torque: [0.0, 0.0, 0.0]  # N*m, constant external torque (SRP ~1e-5); model has none
gyro:
  arw: 1.0e-7              # rad/sqrt(s), angle random walk 0.00034 deg/sqrt(h): space-grade IRU
  bias: [1.5e-8, -1.0e-8, 0.8e-8]  # rad/s, residual bias ~0.003 deg/h after calibration
  quantization: 0.0        # rad/s per LSB (0 = off); a 24-bit IRU read-out is ~1e-8 rad/s
uv_sensor:
  noise: 1.75e-4           # rad (1 sigma) = 0.01 deg, fine UV/sun sensor head
  quantization: 0.0        # rad per LSB (0 = off)
wheels:
  noise: 2.0e-3            # rad/s (1 sigma), tachometer from motor Hall/encoder period counting
  quantization: 0.0        # rad/s per LSB (0 = off)
initial:
  angular_velocity: [0.0, -0.0011, 0.0]  # rad/s; wy = -w0 holds pitch in the rotating frame (C16)
  attitude: [1.0e-3, -1.0e-3, 5.0e-4]    # rad (phi, theta, psi): small pointing error at start
  wheel_speed: [30.0, -20.0, 25.0]       # rad/s, wheels biased off zero (avoid zero crossings)
  estimate: [0.0, 0.0, 0.0]              # rad (phi_hat, theta_hat, psi_hat) at start
  integrator: trim         # eta_x,y,z: 'trim' = values giving u = 0 at the start, or [a, b, c]
