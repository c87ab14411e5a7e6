# Paper case 2: UV sensor Y-axis constant bias increase (theta_u + b). Expected: ARR8 only.
description: >
  UV sensor Y axis (theta_u) gains a constant bias of 0.005 rad (0.29 deg, ~30 sigma of the
  sensor noise) at t = 1000 s; the controller then re-points the body by -b in pitch.
duration: 2000.0
seed: 12
faults:
  - {target: uv_y, type: bias, start: 1000.0, magnitude: 0.005}
