# Campaign of the second packaged example, the skewed-gyro spacecraft (format: docs/campaigns.md;
# the example: docs/examples.md). Model-driven simulator (docs/simulator.md): every run is the
# example's nominal scenario (config/scenarios/skewed_gyros/nominal.yaml: open-loop attitude hold,
# slow 1-2 mN*m torque sines, the noise of a navigation-grade FOG IRU and a star tracker) with the
# run's seed, duration and faults; the FDI is the packaged selection and thresholds beside the
# model (config/selections/skewed_gyros.yaml, config/thresholds/skewed_gyros.yaml).
#
# Every component x every fault type its interface lists (bias, drift, intermittent, scale on
# the sensors; step, drift, intermittent on the actuator torques: no scale, the simulator scales
# measurement equations only) x 3 sizes x 3 seeds, three concurrent pairs, and 40 nominal runs
# of 1800 s (20 h). Sizes in the fault symbol's unit, relative to the noise per 10 Hz sample:
#   gyros g1..g4 4.6e-6 rad/s (drift per s; scale: the reading becomes (1 + m) * h, with body
#     rates of ~4e-5 rad/s in this attitude hold);
#   star tracker q_x, q_y 6e-6, q_z 3.6e-5 (quaternion vector part, angle/2; z sizes x6);
#   actuators: torque error N*m against commands of 1-2e-3 N*m (the packaged act_y case: 5e-3).
# "small" near the noise, "medium" the packaged cases' sizes, "large" far above. A constant
# star-tracker error is seen through the kinematics, i.e. its derivative: only at its onset
# (docs/examples.md), which this campaign measures.
name: skewed_gyros
description: >
  Skewed-gyro spacecraft (4-gyro pyramid IRU, star tracker, torque actuators) on the
  model-driven simulator: single faults on every component and applicable fault type at three
  sizes, concurrent pairs, and 20 h of nominal flight, under the packaged selection.
model: skewed_gyros               # config/models/skewed_gyros.yaml (interface beside it)
scenario: nominal                 # config/scenarios/skewed_gyros/nominal.yaml
duration: 400.0                   # s per fault run: >= 250 s after onset
onset: {uniform: [100.0, 150.0]}  # s; drawn per run from its run id
seeds: {first: 1, count: 3}
faults:
  # --- gyros (rad/s) ---
  - {targets: [gyro_a, gyro_b, gyro_c, gyro_d], type: bias, sizes: {small: 5.0e-6, medium: 2.0e-5, large: 1.0e-4}}
  - {targets: [gyro_a, gyro_b, gyro_c, gyro_d], type: drift, sizes: {small: 2.0e-8, medium: 2.0e-7, large: 2.0e-6}}
  - {targets: [gyro_a, gyro_b, gyro_c, gyro_d], type: intermittent, sizes: {small: 5.0e-6, medium: 2.0e-5, large: 1.0e-4},
     params: {period_s: 20.0, duty: 0.5}}
  - {targets: [gyro_a, gyro_b, gyro_c, gyro_d], type: scale, sizes: {small: 0.05, medium: 0.3, large: 2.0}}
  # --- star tracker axes (quaternion vector part) ---
  - {targets: [st_x, st_y], type: bias, sizes: {small: 2.0e-5, medium: 1.0e-4, large: 1.0e-3}}
  - {targets: [st_z], type: bias, sizes: {small: 1.2e-4, medium: 6.0e-4, large: 6.0e-3}}
  - {targets: [st_x, st_y], type: drift, sizes: {small: 5.0e-7, medium: 5.0e-6, large: 5.0e-5}}
  - {targets: [st_z], type: drift, sizes: {small: 3.0e-6, medium: 3.0e-5, large: 3.0e-4}}
  - {targets: [st_x, st_y], type: intermittent, sizes: {small: 2.0e-5, medium: 1.0e-4, large: 1.0e-3},
     params: {period_s: 20.0, duty: 0.5}}
  - {targets: [st_z], type: intermittent, sizes: {small: 1.2e-4, medium: 6.0e-4, large: 6.0e-3},
     params: {period_s: 20.0, duty: 0.5}}
  - {targets: [st_x, st_y, st_z], type: scale, sizes: {small: 0.01, medium: 0.1, large: 1.0}}
  # --- actuators (N*m) ---
  - {targets: [act_x, act_y, act_z], type: step, sizes: {small: 2.0e-4, medium: 1.0e-3, large: 5.0e-3}}
  - {targets: [act_x, act_y, act_z], type: drift, sizes: {small: 1.0e-6, medium: 1.0e-5, large: 1.0e-4}}
  - {targets: [act_x, act_y, act_z], type: intermittent, sizes: {small: 2.0e-4, medium: 1.0e-3, large: 5.0e-3},
     params: {period_s: 20.0, duty: 0.5}}
pairs:   # second fault 5 s after the first, medium sizes
  - faults: [{target: gyro_a, type: bias, size: 2.0e-5}, {target: act_y, type: step, size: 1.0e-3, delay: 5.0}]
  - faults: [{target: gyro_b, type: bias, size: 2.0e-5}, {target: st_x, type: drift, size: 5.0e-6, delay: 5.0}]
  - faults: [{target: gyro_c, type: drift, size: 2.0e-7}, {target: gyro_d, type: bias, size: 2.0e-5, delay: 5.0}]
nominal:
  count: 40
  duration: 1800.0                # 40 x 1800 s = 20 h of nominal message time
  first_seed: 1000                # disjoint from the scenario's and the calibration's seeds
