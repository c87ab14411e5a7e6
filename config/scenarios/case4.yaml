# Paper case 4: gyro 3 output saturation (g3 = g_max from t_f). Expected: ARR4 ARR5 ARR6 ARR7.
description: >
  Gyro 3 output pinned at 1.5e-4 rad/s (0.0086 deg/s, far from the true yaw rate of ~1e-7) from
  t = 1850 s. Yaw is observed only through the slow gyrocompassing term (K_psi), so psi_hat
  ramps and the PID yaws the body away (|psi| about 0.4 rad by 2000 s). ARR4 and ARR5 move
  through the gyroscopic products (Iz - Iy)*g2*f3 and (Ix - Iz)*g1*f3, ARR5 weakly.
duration: 2000.0
seed: 14
faults:
  - {target: gyro3, type: saturation, start: 1850.0, magnitude: 1.5e-4}
