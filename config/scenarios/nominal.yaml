# Nominal flight: no fault, 2000 s (the paper's plots run to t = 2000 s).
description: Nominal three-axis pointing in the rotating frame, no fault.
duration: 2000.0
seed: 1
faults: []
