# Paper case 3: gyro 1 output saturation (g1 = g_max from t_f). Expected: ARR4 ARR5 ARR6 ARR7.
description: >
  Gyro 1 output pinned at 1e-3 rad/s (0.057 deg/s, about 1000 times the true roll rate) from
  t = 1850 s. The roll loop loses its rate damping (the D term sees a constant) and the
  estimator believes the body rolls, so the closed loop diverges slowly (|phi| reaches about
  0.2 rad by 2000 s, wheel 1 at its torque limit): onset late enough that the run stays near
  the small-angle regime of the model. ARR5 moves only through (Ix - Iz)*g3*f1 (weak).
duration: 2000.0
seed: 13
faults:
  - {target: gyro1, type: saturation, start: 1850.0, magnitude: 1.0e-3}
