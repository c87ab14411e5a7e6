# Paper case 5: wheel 1 friction torque increase (J1 dvarpi1/dt = -ux + T_f). Expected: ARR1 only.
description: >
  Wheel 1 bearing friction rises by 0.005 N*m (2.5 % of the motor torque limit) at t = 1000 s;
  the roll loop's integrator takes it up.
duration: 2000.0
seed: 15
faults:
  - {target: wheel1, type: friction, start: 1000.0, magnitude: 0.005}
