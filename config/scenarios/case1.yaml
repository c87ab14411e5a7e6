# Paper case 1: UV sensor X-axis output stuck (phi_u locked from t_f). Expected: ARR7 only.
description: >
  UV sensor X axis (phi_u) stuck at 0.002 rad (0.11 deg) from t = 1000 s. The estimator keeps
  pulling phi_hat towards the frozen reading, so the controller slowly rolls the body away
  (about K_phi * 0.002 = 1e-4 rad/s): a GNC-visible consequence of a frozen sensor.
duration: 2000.0
seed: 11
faults:
  - {target: uv_x, type: stuck, start: 1000.0, magnitude: 0.002}
