note: written by spacecraft-fdi calibrate; read by fdi_node and replay
method: threshold = max(margin * max|r|, k_sigma * 1.4826 * MAD(r)) over the valid ticks (after filter
  warm-up) of the nominal recordings
eval_rate_hz: 10.0
filter: {cutoff_hz: 0.1, leak_time_s: 1000.0, order: 3}
margin: 1.5
k_sigma: 6.0
recordings: [simulated nominal seed 101 1500 s, simulated nominal seed 102 1500 s, simulated nominal seed
    103 1500 s, simulated nominal seed 104 1500 s, simulated nominal seed 105 1500 s]
residuals:
- id: MSO3
  equations: [G1, G2, G3, D2]
  threshold: 0.000708945
  nominal_max: 0.00047263
  nominal_sigma: 0.000109148
  ticks: 74045
  sequential: {block_mean: -4.16787e-09, block_sigma: 4.01942e-05, cusum_sigma: 2.00971e-05, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 3.66921e-06, window_limit: 1.63516e-05, blocks: 740}
- id: MSO5
  equations: [G1, G2, G4, D1]
  threshold: 0.000736071
  nominal_max: 0.000480271
  nominal_sigma: 0.000122678
  ticks: 74045
  sequential: {block_mean: -1.22573e-07, block_sigma: 4.72696e-05, cusum_sigma: 2.36348e-05, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 4.31511e-06, window_limit: 1.923e-05, blocks: 740}
- id: MSO17
  equations: [G2, G4, S3, K3]
  threshold: 2.0424e-05
  nominal_max: 1.33133e-05
  nominal_sigma: 3.404e-06
  ticks: 74045
  sequential: {block_mean: 2.35079e-10, block_sigma: 1.35492e-06, cusum_sigma: 7.70937e-07, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 1.23687e-07, window_limit: 5.51202e-07, blocks: 740}
- id: MSO23
  equations: [G1, G3, D2, D3]
  threshold: 0.000433579
  nominal_max: 0.000289053
  nominal_sigma: 6.77911e-05
  ticks: 74045
  sequential: {block_mean: 1.77325e-07, block_sigma: 2.63468e-05, cusum_sigma: 1.31734e-05, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 2.40512e-06, window_limit: 1.07183e-05, blocks: 740}
- id: MSO31
  equations: [G2, G4, D1, D3]
  threshold: 0.000405803
  nominal_max: 0.000270536
  nominal_sigma: 6.52584e-05
  ticks: 74045
  sequential: {block_mean: 2.09836e-07, block_sigma: 2.41422e-05, cusum_sigma: 1.20711e-05, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 2.20387e-06, window_limit: 9.82141e-06, blocks: 740}
- id: MSO65
  equations: [G1, S1, S3, K1, K3]
  threshold: 1.093e-05
  nominal_max: 7.28663e-06
  nominal_sigma: 1.76849e-06
  ticks: 74045
  sequential: {block_mean: 5.09263e-09, block_sigma: 7.27757e-07, cusum_sigma: 4.1787e-07, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 7.01994e-08, window_limit: 3.12839e-07, blocks: 740}
- id: MSO114
  equations: [G3, S3, K3, D1, D2]
  threshold: 0.00661613
  nominal_max: 0.00441075
  nominal_sigma: 0.000970016
  ticks: 74045
  sequential: {block_mean: -6.37294e-07, block_sigma: 0.000139417, cusum_sigma: 6.97085e-05, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 1.2727e-05, window_limit: 5.6717e-05, blocks: 740}
- id: MSO132
  equations: [G3, G4, S1, S2, K1, K2]
  threshold: 5.30431e-06
  nominal_max: 3.20326e-06
  nominal_sigma: 8.84051e-07
  ticks: 74045
  sequential: {block_mean: -8.493e-09, block_sigma: 5.724e-07, cusum_sigma: 6.42029e-07, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 1.24626e-07, window_limit: 5.5539e-07, blocks: 740}
- id: MSO163
  equations: [S2, S3, K2, K3, D1, D2]
  threshold: 0.00126807
  nominal_max: 0.00084538
  nominal_sigma: 0.000204429
  ticks: 74045
  sequential: {block_mean: -1.13453e-08, block_sigma: 2.81151e-05, cusum_sigma: 1.40575e-05, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 2.56654e-06, window_limit: 1.14376e-05, blocks: 740}
sequential: {block_s: 10.0, window_s: 300.0, delta: 1.0, mtbfa_h: 10000.0, enabled: true}
monitors:
  method: 'PUS-12 style checks per channel: FROZEN (range over frozen_samples <= lsb), NOISE_HIGH/LOW
    (clipped second-difference variance vs 6 noise_sigma^2, Pearson 3-moment bounds at noise_pfa per window
    = false alarms per hour and side / (3600 rate_hz)), RAIL, OUT_OF_RANGE; verdict after `repeat` equal
    results; noise_sigma = 1.4826 MAD(d)/sqrt(6)'
  channels:
    g1:
      lsb: 0.0
      noise_sigma: 4.647585583012324e-06
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.7361111111111114e-11
      rail: 0.02
      range: [-1.0, 1.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    g2:
      lsb: 0.0
      noise_sigma: 4.60973838434023e-06
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.7361111111111114e-11
      rail: 0.02
      range: [-1.0, 1.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    g3:
      lsb: 0.0
      noise_sigma: 4.601698564113025e-06
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.7361111111111114e-11
      rail: 0.02
      range: [-1.0, 1.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    g4:
      lsb: 0.0
      noise_sigma: 4.5739669635982105e-06
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.7361111111111114e-11
      rail: 0.02
      range: [-1.0, 1.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    q_x:
      lsb: 0.0
      noise_sigma: 6.044527742959109e-06
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.7361111111111114e-11
      rail: null
      range: [-1.0, 1.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    q_y:
      lsb: 0.0
      noise_sigma: 6.067568889513161e-06
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.7361111111111114e-11
      rail: null
      range: [-1.0, 1.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    q_z:
      lsb: 0.0
      noise_sigma: 3.593200077869328e-05
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.7361111111111114e-11
      rail: null
      range: [-1.0, 1.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
