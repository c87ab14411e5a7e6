# Smoke campaign: a handful of short runs, for the tests and the demo (format: docs/campaigns.md).
# 300 s runs with the fault at 100 s (the residual filters warm up in ~19 s); two sizes of two
# fault types, one concurrent pair, two nominal runs; the three FDI configurations compared.
name: smoke
description: >
  Tiny campaign exercising every part of the engine: single faults, a concurrent pair, nominal
  runs and the three FDI configurations (paper ARRs, packaged selection, gyro-separating set).
duration: 300.0
onset: 100.0
seeds: [1, 2]
configurations:
  - {name: paper, arrs: paper}
  - {name: selection, arrs: selection.yaml}
  - {name: gyro_separating, arrs: selection_gyro_separating.yaml}
faults:
  - {targets: [uv_y], type: bias, sizes: {small: 2.0e-4, large: 5.0e-3}}
  - {targets: [wheel1], type: friction, sizes: {large: 5.0e-3}, seeds: [1]}
pairs:
  - faults:
      - {target: uv_x, type: bias, size: 5.0e-3}
      - {target: wheel2, type: friction, size: 5.0e-3, delay: 5.0}
    seeds: [1]
nominal:
  count: 2
  duration: 300.0
  first_seed: 1000
