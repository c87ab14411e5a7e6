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
- id: MSO1
  equations: [S1, S2]
  threshold: 0.0570139
  nominal_max: 0.0378912
  nominal_sigma: 0.00950231
  ticks: 74045
  sequential: {block_mean: 0.000422315, block_sigma: 0.00737611, cusum_sigma: 0.0087458, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 740}
- id: MSO2
  equations: [N2, N3, S1, S3]
  threshold: 0.131334
  nominal_max: 0.0725253
  nominal_sigma: 0.0218889
  ticks: 74045
  sequential: {block_mean: 0.000577732, block_sigma: 0.0168125, cusum_sigma: 0.0208764, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 740}
- id: MSO4
  equations: [H1, H2, H3, S1, S4]
  threshold: 0.00578455
  nominal_max: 0.00385637
  nominal_sigma: 0.000310767
  ticks: 74045
  sequential: {block_mean: -4.11596e-05, block_sigma: 0.000357313, cusum_sigma: 0.000599252, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 740}
- id: MSO5
  equations: [H1, H2, H3, S2, S4]
  threshold: 0.00578163
  nominal_max: 0.00385442
  nominal_sigma: 0.000311943
  ticks: 74045
  sequential: {block_mean: -4.22338e-05, block_sigma: 0.00035737, cusum_sigma: 0.000601991, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 740}
- id: MSO7
  equations: [H4, N1, S2, S3, S4]
  threshold: 13.6051
  nominal_max: 9.07004
  nominal_sigma: 2.17492
  ticks: 74045
  sequential: {block_mean: 0.00862658, block_sigma: 0.851063, cusum_sigma: 0.425532, cusum_k: 0.5, cusum_h: 13.9304,
    window_sigma: 0.0776911, window_limit: 0.346225, blocks: 740}
- id: MSO12
  equations: [H1, H2, H3, H4, N1, S1, S3]
  threshold: 14.0423
  nominal_max: 9.36154
  nominal_sigma: 2.19697
  ticks: 74045
  sequential: {block_mean: 0.00254108, block_sigma: 0.852854, cusum_sigma: 0.426427, cusum_k: 0.5, cusum_h: 13.9304,
    window_sigma: 0.0778546, window_limit: 0.346954, blocks: 740}
sequential: {block_s: 10.0, window_s: 300.0, delta: 1.0, mtbfa_h: 10000.0, enabled: true}
monitors:
  method: 'PUS-12 style checks per channel: FROZEN (range over frozen_samples <= lsb), NOISE_HIGH/LOW
    (clipped second-difference variance vs 6 noise_sigma^2, Pearson 3-moment bounds at noise_pfa per window
    = false alarms per hour and side / (3600 rate_hz)), RAIL, OUT_OF_RANGE; verdict after `repeat` equal
    results; noise_sigma = 1.4826 MAD(d)/sqrt(6)'
  channels:
    y_Ta:
      lsb: 0.0
      noise_sigma: 0.020634942954261378
      frozen_samples: 5
      noise_window: 30
      noise_pfa: 1.7361111111111112e-10
      rail: null
      range: [-80.0, 120.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    y_Tb:
      lsb: 0.0
      noise_sigma: 0.020387079363462002
      frozen_samples: 5
      noise_window: 30
      noise_pfa: 1.7361111111111112e-10
      rail: null
      range: [-80.0, 120.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    y_Tr:
      lsb: 0.0
      noise_sigma: 0.04962938095842016
      frozen_samples: 5
      noise_window: 30
      noise_pfa: 1.7361111111111112e-10
      rail: null
      range: [-120.0, 120.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    y_I:
      lsb: 0.0
      noise_sigma: 0.0019889113132449945
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.7361111111111114e-11
      rail: null
      range: [-1.0, 2.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
