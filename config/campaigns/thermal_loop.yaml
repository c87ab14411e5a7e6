# Campaign of the third packaged example, the payload thermal control loop (format:
# docs/campaigns.md; the example: docs/examples.md). Model-driven simulator (docs/simulator.md):
# every run is the example's nominal scenario (config/scenarios/thermal_loop/nominal.yaml: duty
# demand 0.55 + 0.6 sin(2 pi t/400 s) saturating at 0 and 1, 28 V bus with a 0.4 V ripple,
# thermistors at 1 Hz, the heater line at 10 Hz) with the run's seed, duration and faults; the
# FDI is the packaged selection and thresholds beside the model
# (config/selections/thermal_loop.yaml, config/thresholds/thermal_loop.yaml).
#
# Every component x every fault type its interface lists (bias, drift, step, intermittent,
# scale, stuck, saturation, noise, dropout on the four sensors; step and drift on the heater's
# process fault f_h) x 3 sizes x 2 seeds, three concurrent pairs, and 40 nominal runs of
# 1800 s (20 h). Sizes in the fault symbol's or reading's unit, against the noise per sample
# and the nominal readings (nominal.yaml, 1800 s):
#   plate thermistors A, B: noise 0.02 K, reading 19.2 ... 20.9 degC;
#   radiator thermistor: noise 0.05 K, reading 7.1 ... 8.8 degC;
#   heater current: noise 2 mA, reading 0 ... 0.53 A (mean 0.30 A);
#   heater delamination f_h: heat lost before the plate, W, against a heater power of
#     0 ... 16 W (mean 8.6 W).
# "small" near the noise (bias ~2 sigma), "medium" the packaged cases' sizes (0.3 K plate bias,
# 5e-5 A/s current drift, 3 W delamination), "large" far above. scale m: the reading becomes
# (1 + m) * h, sized to the bias it makes at the mean reading. stuck: null = frozen at the last
# reading, else held at m (the mean reading, then far off); saturation: pinned at the rail m
# (just above the nominal maximum, then further); noise: the added sigma that makes the
# channel's total noise x2 / x5 / x20; dropout: the outage in s (the thermistors publish at
# 1 Hz: 2 s is one or two missing samples). Cost on one worker: ~1.5-2 s CPU per 400 s fault
# run, ~5-7 s per 1800 s nominal run, ~12 min CPU in all (bench/RESULTS.md, "Model
# campaigns"); 2 seeds rather than the skewed campaign's 3, so that the whole campaign stays
# well within 25 min of CPU on one worker of the loaded shared machine.
name: thermal_loop
description: >
  Payload thermal control loop (plate thermistors A and B, radiator thermistor, heater current
  sensor, heater foil delamination) on the model-driven simulator: single faults on every
  component and applicable fault type at three sizes, concurrent pairs, and 20 h of nominal
  operation, under the packaged selection.
model: thermal_loop               # config/models/thermal_loop.yaml (interface beside it)
scenario: nominal                 # config/scenarios/thermal_loop/nominal.yaml
duration: 400.0                   # s per fault run: >= 250 s after onset
onset: {uniform: [100.0, 150.0]}  # s; drawn per run from its run id (0 false alarms in the
                                  # 40 nominal runs, warm-up included)
seeds: {first: 1, count: 2}
faults:
  # --- plate thermistors A and B (degC; drift K/s) ---
  - {targets: [thermistor_a, thermistor_b], type: bias, sizes: {small: 0.04, medium: 0.3, large: 3.0}}
  - {targets: [thermistor_a, thermistor_b], type: drift, sizes: {small: 1.0e-4, medium: 1.0e-3, large: 1.0e-2}}
  - {targets: [thermistor_a, thermistor_b], type: step, sizes: {small: 0.04, medium: 0.3, large: 3.0}}
  - {targets: [thermistor_a, thermistor_b], type: intermittent, sizes: {small: 0.04, medium: 0.3, large: 3.0},
     params: {period_s: 20.0, duty: 0.5}}
  - {targets: [thermistor_a, thermistor_b], type: scale, sizes: {small: 0.002, medium: 0.015, large: 0.15}}
  - {targets: [thermistor_a, thermistor_b], type: stuck, sizes: {last: null, medium: 20.0, large: 0.0}}
  - {targets: [thermistor_a, thermistor_b], type: saturation, sizes: {small: 21.0, medium: 30.0, large: 120.0}}
  - {targets: [thermistor_a, thermistor_b], type: noise, sizes: {small: 0.035, medium: 0.098, large: 0.4}}
  - {targets: [thermistor_a, thermistor_b], type: dropout, sizes: {small: 2.0, medium: 10.0, large: 60.0}}
  # --- radiator thermistor (degC; drift K/s) ---
  - {targets: [thermistor_r], type: bias, sizes: {small: 0.1, medium: 0.5, large: 5.0}}
  - {targets: [thermistor_r], type: drift, sizes: {small: 3.0e-4, medium: 3.0e-3, large: 3.0e-2}}
  - {targets: [thermistor_r], type: step, sizes: {small: 0.1, medium: 0.5, large: 5.0}}
  - {targets: [thermistor_r], type: intermittent, sizes: {small: 0.1, medium: 0.5, large: 5.0},
     params: {period_s: 20.0, duty: 0.5}}
  - {targets: [thermistor_r], type: scale, sizes: {small: 0.0125, medium: 0.06, large: 0.6}}
  - {targets: [thermistor_r], type: stuck, sizes: {last: null, medium: 8.0, large: 0.0}}
  - {targets: [thermistor_r], type: saturation, sizes: {small: 9.0, medium: 15.0, large: 120.0}}
  - {targets: [thermistor_r], type: noise, sizes: {small: 0.087, medium: 0.245, large: 1.0}}
  - {targets: [thermistor_r], type: dropout, sizes: {small: 2.0, medium: 10.0, large: 60.0}}
  # --- heater current sensor (A; drift A/s) ---
  - {targets: [current_sensor], type: bias, sizes: {small: 0.004, medium: 0.02, large: 0.2}}
  - {targets: [current_sensor], type: drift, sizes: {small: 1.0e-5, medium: 5.0e-5, large: 5.0e-4}}
  - {targets: [current_sensor], type: step, sizes: {small: 0.004, medium: 0.02, large: 0.2}}
  - {targets: [current_sensor], type: intermittent, sizes: {small: 0.004, medium: 0.02, large: 0.2},
     params: {period_s: 20.0, duty: 0.5}}
  - {targets: [current_sensor], type: scale, sizes: {small: 0.013, medium: 0.07, large: 0.7}}
  - {targets: [current_sensor], type: stuck, sizes: {last: null, medium: 0.3, large: 0.0}}
  - {targets: [current_sensor], type: saturation, sizes: {small: 0.55, medium: 1.0, large: 2.0}}
  - {targets: [current_sensor], type: noise, sizes: {small: 3.5e-3, medium: 9.8e-3, large: 4.0e-2}}
  - {targets: [current_sensor], type: dropout, sizes: {small: 0.3, medium: 5.0, large: 60.0}}
  # --- heater foil delamination (process fault f_h, W; drift W/s) ---
  - {targets: [heater], type: step, sizes: {small: 0.5, medium: 3.0, large: 8.0}}
  - {targets: [heater], type: drift, sizes: {small: 1.0e-3, medium: 1.0e-2, large: 2.0e-2}}
pairs:   # second fault 5 s after the first, medium sizes
  - faults: [{target: thermistor_a, type: bias, size: 0.3}, {target: current_sensor, type: bias, size: 0.02, delay: 5.0}]
  - faults: [{target: thermistor_b, type: drift, size: 1.0e-3}, {target: thermistor_r, type: bias, size: 0.5, delay: 5.0}]
  - faults: [{target: current_sensor, type: drift, size: 5.0e-5}, {target: heater, type: step, size: 3.0, delay: 5.0}]
nominal:
  count: 40
  duration: 1800.0                # 40 x 1800 s = 20 h of nominal message time
  first_seed: 1000                # disjoint from the scenario's and the calibration's seeds
