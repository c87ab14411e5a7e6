# Standard verification campaign (issue 12; format: docs/campaigns.md).
# Every component x every fault type that applies to it x 3 sizes x 5 seeds, 7 concurrent pairs
# in different components, and 50 nominal runs of 7210 s (100.1 h of nominal message time).
# Sizes are in the target signal's units (gyro rad/s, UV rad, wheel tachometer rad/s; drift per
# s; scale a factor; friction N*m; noise a per-sample sigma; dropout the outage in s; stuck the
# held value, null = frozen at the last value; saturation the rail value). "small" sits near
# the noise that sets the detection limit (gyro 3.2e-7 rad/s per sample, UV 1.75e-4 rad,
# tachometer 2e-3 rad/s), "medium" a few times above, "large" far above. Noise sizes are the added
# sigma that makes the channel's total noise x2 / x5 / x20 (issue 11's goal: a x5 increase).
# Cost: 0.91e6 s simulated, each replayed under 2 distinct ARR sets (the packaged selection is
# the paper's 8 ARRs: one replay serves both): see bench/RESULTS.md (bench_campaign.py).
name: standard
description: >
  Single faults on every component and fault type at three sizes, concurrent pairs, and 100 h of
  nominal flight; the paper's ARRs, the packaged selection and the gyro-separating set compared.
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
  count: 50            # seeds 1000..1049, none shared with the calibration seeds (101-105)
  duration: 7210.0     # s each: 50 x 7210 s = 100.1 h of nominal message time
  first_seed: 1000
