# Flight-evidence campaign (issue 26; format: docs/campaigns.md): the standard campaign's fault
# grid (every component x applicable fault type x 3 sizes x 5 seeds, the 7 concurrent pairs;
# copied from standard.yaml, keep the two in step) and 1000 nominal hours: 500 runs of 7210 s
# (1001.4 h of nominal message time, seeds 1000-1499, none shared with the calibration seeds
# 101-105). Zero false alarms in 1001.4 h bound the rate at 2.996 / 1001.4 h = 0.00299/h (one-sided
# 95 % Poisson bound, campaign/stats.py), the flight FDIR's <= 0.003/h; the standard campaign's
# 100 h bound it at 0.030/h. Cost: 4.15e6 s simulated, each replayed once per distinct ARR set (2)
# in one pass over its samples: bench/RESULTS.md (bench_campaign_throughput.py).
# Sizes are in the target signal's units (see standard.yaml for their derivation).
name: flight
description: >
  The standard fault grid (single faults on every component and fault type at three sizes,
  concurrent pairs) and 1000 h of nominal flight (false-alarm bound <= 0.003/h at zero alarms);
  the paper's ARRs, the packaged selection and the gyro-separating set compared.
duration: 600.0                   # s per fault run: >= 450 s after onset (slow drifts: 400 s)
onset: {uniform: [100.0, 150.0]}  # s; drawn per run from its run id (after the 19 s warm-up)
seeds: {first: 1, count: 5}
configurations:
  - {name: paper, arrs: paper}
  - {name: selection, arrs: selection.yaml}
  - {name: gyro_separating, arrs: selection_gyro_separating.yaml}
faults:
  # --- gyros (rad/s) ---
  - {targets: [gyro1, gyro2, gyro3], type: bias, sizes: {small: 2.0e-6, medium: 1.0e-5, large: 1.0e-4}}
  - {targets: [gyro1, gyro2, gyro3], type: drift, sizes: {small: 1.0e-8, medium: 1.0e-7, large: 1.0e-6}}
  - {targets: [gyro1, gyro2, gyro3], type: stuck, sizes: {last: null, medium: 1.0e-4, large: 1.0e-3}}
  - {targets: [gyro1, gyro2, gyro3], type: saturation, sizes: {small: 1.5e-4, medium: 1.0e-3, large: 2.0e-2}}
  - {targets: [gyro1, gyro2, gyro3], type: scale, sizes: {small: 1.01, medium: 1.1, large: 2.0}}
  - {targets: [gyro1, gyro2, gyro3], type: noise, sizes: {small: 5.5e-7, medium: 1.55e-6, large: 6.3e-6}}
  - {targets: [gyro1, gyro2, gyro3], type: dropout, sizes: {small: 0.3, medium: 5.0, large: 60.0}}
  # --- UV sensor axes (rad) ---
  - {targets: [uv_x, uv_y], type: bias, sizes: {small: 2.0e-4, medium: 1.0e-3, large: 5.0e-3}}
  - {targets: [uv_x, uv_y], type: drift, sizes: {small: 1.0e-7, medium: 1.0e-6, large: 1.0e-5}}
  - {targets: [uv_x, uv_y], type: stuck, sizes: {last: null, medium: 2.0e-3, large: 1.0e-2}}
  - {targets: [uv_x, uv_y], type: saturation, sizes: {small: 2.0e-3, medium: 1.0e-2, large: 5.0e-2}}
  - {targets: [uv_x, uv_y], type: scale, sizes: {small: 1.05, medium: 1.5, large: 3.0}}
  - {targets: [uv_x, uv_y], type: noise, sizes: {small: 3.0e-4, medium: 8.6e-4, large: 3.5e-3}}
  - {targets: [uv_x, uv_y], type: dropout, sizes: {small: 0.3, medium: 5.0, large: 60.0}}
  # --- reaction wheels (tachometer rad/s; friction N*m) ---
  - {targets: [wheel1, wheel2, wheel3], type: bias, sizes: {small: 4.0e-3, medium: 2.0e-2, large: 1.0e-1}}
  - {targets: [wheel1, wheel2, wheel3], type: drift, sizes: {small: 1.0e-5, medium: 1.0e-4, large: 1.0e-3}}
  - {targets: [wheel1, wheel2, wheel3], type: stuck, sizes: {last: null, medium: 0.0, large: 100.0}}
  - {targets: [wheel1, wheel2, wheel3], type: saturation, sizes: {small: 35.0, medium: 50.0, large: 100.0}}
  - {targets: [wheel1, wheel2, wheel3], type: scale, sizes: {small: 1.001, medium: 1.01, large: 1.1}}
  - {targets: [wheel1, wheel2, wheel3], type: friction, sizes: {small: 5.0e-4, medium: 2.0e-3, large: 5.0e-3}}
  - {targets: [wheel1, wheel2, wheel3], type: noise, sizes: {small: 3.5e-3, medium: 9.8e-3, large: 4.0e-2}}
  - {targets: [wheel1, wheel2, wheel3], type: dropout, sizes: {small: 0.3, medium: 5.0, large: 60.0}}
pairs:   # second fault 5 s after the first (issue 11: onsets within 10 s), medium sizes
  - faults: [{target: uv_x, type: bias, size: 1.0e-3}, {target: wheel1, type: friction, size: 2.0e-3, delay: 5.0}]
    label: medium
  - faults: [{target: uv_y, type: bias, size: 1.0e-3}, {target: wheel3, type: friction, size: 2.0e-3, delay: 5.0}]
    label: medium
  - faults: [{target: gyro1, type: bias, size: 1.0e-5}, {target: wheel2, type: friction, size: 2.0e-3, delay: 5.0}]
    label: medium
  - faults: [{target: gyro2, type: bias, size: 1.0e-5}, {target: uv_x, type: bias, size: 1.0e-3, delay: 5.0}]
    label: medium
  - faults: [{target: gyro3, type: drift, size: 1.0e-7}, {target: uv_y, type: bias, size: 1.0e-3, delay: 5.0}]
    label: medium
  - faults: [{target: wheel1, type: bias, size: 2.0e-2}, {target: wheel3, type: friction, size: 2.0e-3, delay: 5.0}]
    label: medium
  - faults: [{target: uv_x, type: stuck}, {target: gyro2, type: noise, size: 1.0e-5, delay: 5.0}]
    label: medium
nominal:
  count: 500           # seeds 1000..1499, none shared with the calibration seeds (101-105)
  duration: 7210.0     # s each: 500 x 7210 s = 1001.4 h of nominal message time
  first_seed: 1000
