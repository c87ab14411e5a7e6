note: written by spacecraft-fdi calibrate; read by fdi_node and replay
method: threshold = max(margin * max|r|, k_sigma * 1.4826 * MAD(r)) over the valid ticks (after filter
  warm-up) of the nominal recordings
eval_rate_hz: 10.0
filter: {cutoff_hz: 0.1, leak_time_s: 1000.0, order: 3}
margin: 1.5
k_sigma: 6.0
recordings: [simulated nominal seed 101, simulated nominal seed 102, simulated nominal seed 103, simulated
    nominal seed 104, simulated nominal seed 105]
residuals:
- id: ARR16
  equations: [C1, C2, C3, C5, C13, C16, C22]
  threshold: 4.26165e-05
  nominal_max: 2.8411e-05
  nominal_sigma: 6.91987e-06
  ticks: 99045
  sequential: {block_mean: -5.09452e-09, block_sigma: 2.67151e-06, cusum_sigma: 1.33575e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 2.43874e-07, window_limit: 1.08681e-06, blocks: 990}
- id: ARR17
  equations: [C1, C2, C3, C12, C13, C21, C22]
  threshold: 9.12223e-05
  nominal_max: 6.05592e-05
  nominal_sigma: 1.52037e-05
  ticks: 99045
  sequential: {block_mean: 2.92641e-09, block_sigma: 5.95929e-06, cusum_sigma: 2.97964e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: ARR18
  equations: [C1, C2, C3, C12, C14, C21, C23]
  threshold: 9.12223e-05
  nominal_max: 6.05592e-05
  nominal_sigma: 1.52037e-05
  ticks: 99045
  sequential: {block_mean: 2.92641e-09, block_sigma: 5.95929e-06, cusum_sigma: 2.97964e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: ARR19
  equations: [C1, C2, C3, C13, C14, C22, C23]
  threshold: 8.56561e-05
  nominal_max: 5.71041e-05
  nominal_sigma: 1.29678e-05
  ticks: 99045
  sequential: {block_mean: 7.50292e-09, block_sigma: 4.97958e-06, cusum_sigma: 2.48979e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: ARR22
  equations: [C1, C2, C3, C4, C12, C15, C17, C21]
  threshold: 9.12223e-05
  nominal_max: 6.05592e-05
  nominal_sigma: 1.52037e-05
  ticks: 99045
  sequential: {block_mean: 2.92641e-09, block_sigma: 5.95929e-06, cusum_sigma: 2.97964e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: ARR23
  equations: [C1, C2, C3, C4, C14, C15, C17, C23]
  threshold: 6.51886e-05
  nominal_max: 4.33357e-05
  nominal_sigma: 1.08648e-05
  ticks: 99045
  sequential: {block_mean: -1.89749e-09, block_sigma: 4.25957e-06, cusum_sigma: 2.12979e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: ARR24
  equations: [C1, C2, C3, C12, C13, C14, C21, C22, C23]
  threshold: 9.12223e-05
  nominal_max: 6.05592e-05
  nominal_sigma: 1.52037e-05
  ticks: 99045
  sequential: {block_mean: 2.92641e-09, block_sigma: 5.95929e-06, cusum_sigma: 2.97964e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: ARR25
  equations: [C1, C2, C3, C4, C12, C14, C15, C17, C21, C23]
  threshold: 9.12223e-05
  nominal_max: 6.05592e-05
  nominal_sigma: 1.52037e-05
  ticks: 99045
  sequential: {block_mean: 2.92641e-09, block_sigma: 5.95929e-06, cusum_sigma: 2.97964e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: ARR1
  equations: [C18, C21]
  threshold: 2.3287e-05
  nominal_max: 1.4208e-05
  nominal_sigma: 3.88117e-06
  ticks: 99045
  sequential: {block_mean: 4.28796e-09, block_sigma: 1.45652e-06, cusum_sigma: 7.2826e-07, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 1.32961e-07, window_limit: 5.92534e-07, blocks: 990}
- id: ARR2
  equations: [C19, C22]
  threshold: 2.42018e-05
  nominal_max: 1.61345e-05
  nominal_sigma: 3.93076e-06
  ticks: 99045
  sequential: {block_mean: -8.88373e-10, block_sigma: 1.53694e-06, cusum_sigma: 7.68468e-07, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 1.40302e-07, window_limit: 6.25248e-07, blocks: 990}
- id: ARR3
  equations: [C20, C23]
  threshold: 2.43668e-05
  nominal_max: 1.62445e-05
  nominal_sigma: 3.99028e-06
  ticks: 99045
  sequential: {block_mean: -4.84947e-10, block_sigma: 1.61055e-06, cusum_sigma: 8.05277e-07, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 1.47023e-07, window_limit: 6.55198e-07, blocks: 990}
- id: MSO1
  equations: [C18]
  threshold: 2.3287e-05
  nominal_max: 1.4208e-05
  nominal_sigma: 3.88117e-06
  ticks: 99045
  sequential: {block_mean: 4.28796e-09, block_sigma: 1.45652e-06, cusum_sigma: 7.2826e-07, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 1.32961e-07, window_limit: 5.92534e-07, blocks: 990}
- id: MSO2
  equations: [C19]
  threshold: 2.42018e-05
  nominal_max: 1.61345e-05
  nominal_sigma: 3.93076e-06
  ticks: 99045
  sequential: {block_mean: -8.88373e-10, block_sigma: 1.53694e-06, cusum_sigma: 7.68468e-07, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 1.40302e-07, window_limit: 6.25248e-07, blocks: 990}
- id: MSO3
  equations: [C20]
  threshold: 2.43668e-05
  nominal_max: 1.62445e-05
  nominal_sigma: 3.99028e-06
  ticks: 99045
  sequential: {block_mean: -4.84947e-10, block_sigma: 1.61055e-06, cusum_sigma: 8.05277e-07, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 1.47023e-07, window_limit: 6.55198e-07, blocks: 990}
- id: MSO4
  equations: [C2, C5, C16]
  threshold: 4.26165e-05
  nominal_max: 2.8411e-05
  nominal_sigma: 6.91987e-06
  ticks: 99045
  sequential: {block_mean: -5.09452e-09, block_sigma: 2.67151e-06, cusum_sigma: 1.33575e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 2.43874e-07, window_limit: 1.08681e-06, blocks: 990}
- id: MSO5
  equations: [C1, C2, C3, C12, C21]
  threshold: 9.12223e-05
  nominal_max: 6.05592e-05
  nominal_sigma: 1.52037e-05
  ticks: 99045
  sequential: {block_mean: 2.92641e-09, block_sigma: 5.95929e-06, cusum_sigma: 2.97964e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO6
  equations: [C1, C2, C3, C13, C22]
  threshold: 8.56561e-05
  nominal_max: 5.71041e-05
  nominal_sigma: 1.29678e-05
  ticks: 99045
  sequential: {block_mean: 7.50292e-09, block_sigma: 4.97958e-06, cusum_sigma: 2.48979e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO7
  equations: [C1, C2, C3, C14, C23]
  threshold: 6.51886e-05
  nominal_max: 4.33357e-05
  nominal_sigma: 1.08648e-05
  ticks: 99045
  sequential: {block_mean: -1.89749e-09, block_sigma: 4.25957e-06, cusum_sigma: 2.12979e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO8
  equations: [C1, C3, C4, C15, C17]
  threshold: 4.17471e-05
  nominal_max: 2.63692e-05
  nominal_sigma: 6.95785e-06
  ticks: 99045
  sequential: {block_mean: -4.82095e-07, block_sigma: 2.62772e-06, cusum_sigma: 1.31386e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 2.39877e-07, window_limit: 1.069e-06, blocks: 990}
- id: MSO9
  equations: [C1, C3, C5, C12, C16, C21]
  threshold: 9.12224e-05
  nominal_max: 6.0559e-05
  nominal_sigma: 1.52037e-05
  ticks: 99045
  sequential: {block_mean: 2.92541e-09, block_sigma: 5.95929e-06, cusum_sigma: 2.97964e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO10
  equations: [C1, C3, C5, C13, C16, C22]
  threshold: 0.00169208
  nominal_max: 0.00112805
  nominal_sigma: 6.93114e-06
  ticks: 99045
  sequential: {block_mean: -0.00109958, block_sigma: 2.68439e-06, cusum_sigma: 1.34219e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO11
  equations: [C1, C3, C5, C14, C16, C23]
  threshold: 6.51826e-05
  nominal_max: 4.33367e-05
  nominal_sigma: 1.08638e-05
  ticks: 99045
  sequential: {block_mean: -1.90547e-09, block_sigma: 4.25954e-06, cusum_sigma: 2.12977e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO12
  equations: [C1, C2, C12, C13, C21, C22]
  threshold: 1.88561e-05
  nominal_max: 1.25707e-05
  nominal_sigma: 2.85068e-06
  ticks: 99045
  sequential: {block_mean: 1.5577e-09, block_sigma: 1.09461e-06, cusum_sigma: 5.47305e-07, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO13
  equations: [C1, C2, C12, C14, C21, C23]
  threshold: 9.12248e-05
  nominal_max: 6.05615e-05
  nominal_sigma: 1.52041e-05
  ticks: 99045
  sequential: {block_mean: 1.28325e-08, block_sigma: 5.95919e-06, cusum_sigma: 2.97959e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO14
  equations: [C1, C2, C13, C14, C22, C23]
  threshold: 8.56561e-05
  nominal_max: 5.71041e-05
  nominal_sigma: 1.29678e-05
  ticks: 99045
  sequential: {block_mean: 7.4833e-09, block_sigma: 4.97958e-06, cusum_sigma: 2.48979e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO15
  equations: [C1, C3, C12, C13, C21, C22]
  threshold: 9.12422e-05
  nominal_max: 6.05703e-05
  nominal_sigma: 1.5207e-05
  ticks: 99045
  sequential: {block_mean: 1.0712e-08, block_sigma: 5.95928e-06, cusum_sigma: 2.97964e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO16
  equations: [C1, C3, C12, C14, C21, C23]
  threshold: 2.38374e-07
  nominal_max: 1.58916e-07
  nominal_sigma: 1.05678e-09
  ticks: 99045
  sequential: {block_mean: -2.54567e-11, block_sigma: 3.13574e-09, cusum_sigma: 1.56787e-09, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO17
  equations: [C1, C3, C13, C14, C22, C23]
  threshold: 6.51765e-05
  nominal_max: 4.34241e-05
  nominal_sigma: 1.08627e-05
  ticks: 99045
  sequential: {block_mean: 1.96735e-07, block_sigma: 4.29921e-06, cusum_sigma: 2.1496e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO18
  equations: [C2, C3, C12, C13, C21, C22]
  threshold: 8.56561e-05
  nominal_max: 5.71041e-05
  nominal_sigma: 1.29678e-05
  ticks: 99045
  sequential: {block_mean: 7.49295e-09, block_sigma: 4.97958e-06, cusum_sigma: 2.48979e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO19
  equations: [C2, C3, C12, C14, C21, C23]
  threshold: 6.52535e-05
  nominal_max: 4.35024e-05
  nominal_sigma: 1.08682e-05
  ticks: 99045
  sequential: {block_mean: 1.47108e-07, block_sigma: 4.25977e-06, cusum_sigma: 2.12989e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO20
  equations: [C2, C3, C13, C14, C22, C23]
  threshold: 1.88564e-05
  nominal_max: 1.25709e-05
  nominal_sigma: 2.85178e-06
  ticks: 99045
  sequential: {block_mean: 1.60861e-09, block_sigma: 1.09484e-06, cusum_sigma: 5.47419e-07, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO21
  equations: [C1, C2, C4, C12, C15, C17, C21]
  threshold: 4.2174e-05
  nominal_max: 2.63915e-05
  nominal_sigma: 7.029e-06
  ticks: 99045
  sequential: {block_mean: 1.29934e-07, block_sigma: 2.74446e-06, cusum_sigma: 2.56916e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 7.33439e-07, window_limit: 3.26852e-06, blocks: 990}
- id: MSO22
  equations: [C1, C2, C4, C13, C15, C17, C22]
  threshold: 1.99443
  nominal_max: 1.32962
  nominal_sigma: 0.133244
  ticks: 99045
  sequential: {block_mean: -0.110436, block_sigma: 0.300653, cusum_sigma: 0.946817, cusum_k: 0.5, cusum_h: 13.9304,
    window_sigma: 0.296249, window_limit: 1.32021, blocks: 990}
- id: MSO23
  equations: [C1, C2, C4, C14, C15, C17, C23]
  threshold: 4.1727e-05
  nominal_max: 2.63072e-05
  nominal_sigma: 6.9545e-06
  ticks: 99045
  sequential: {block_mean: 4.5014e-07, block_sigma: 2.62797e-06, cusum_sigma: 1.31399e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 2.399e-07, window_limit: 1.0691e-06, blocks: 990}
- id: MSO24
  equations: [C2, C3, C4, C12, C15, C17, C21]
  threshold: 4.17355e-05
  nominal_max: 2.56942e-05
  nominal_sigma: 6.95592e-06
  ticks: 99045
  sequential: {block_mean: -1.9542e-07, block_sigma: 2.63156e-06, cusum_sigma: 1.31578e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO25
  equations: [C2, C3, C4, C13, C15, C17, C22]
  threshold: 8.56561e-05
  nominal_max: 5.71041e-05
  nominal_sigma: 1.29678e-05
  ticks: 99045
  sequential: {block_mean: 7.49766e-09, block_sigma: 4.97958e-06, cusum_sigma: 2.48979e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO26
  equations: [C2, C3, C4, C14, C15, C17, C23]
  threshold: 6.79153e-05
  nominal_max: 4.52769e-05
  nominal_sigma: 1.09838e-05
  ticks: 99045
  sequential: {block_mean: 1.04093e-07, block_sigma: 4.27801e-06, cusum_sigma: 2.139e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO27
  equations: [C1, C5, C12, C13, C16, C21, C22]
  threshold: 0.0113915
  nominal_max: 0.00759432
  nominal_sigma: 0.00166197
  ticks: 99045
  sequential: {block_mean: -5.53976e-08, block_sigma: 0.000215766, cusum_sigma: 0.000107883, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO28
  equations: [C1, C5, C12, C14, C16, C21, C23]
  threshold: 9.12244e-05
  nominal_max: 6.05614e-05
  nominal_sigma: 1.52041e-05
  ticks: 99045
  sequential: {block_mean: 1.28334e-08, block_sigma: 5.95919e-06, cusum_sigma: 2.97959e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO29
  equations: [C1, C5, C13, C14, C16, C22, C23]
  threshold: 0.0513615
  nominal_max: 0.034241
  nominal_sigma: 0.00755697
  ticks: 99045
  sequential: {block_mean: -1.96404e-07, block_sigma: 0.000981109, cusum_sigma: 0.000490554, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO30
  equations: [C3, C5, C12, C13, C16, C21, C22]
  threshold: 0.0513615
  nominal_max: 0.034241
  nominal_sigma: 0.00755697
  ticks: 99045
  sequential: {block_mean: -1.96394e-07, block_sigma: 0.000981109, cusum_sigma: 0.000490554, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO31
  equations: [C3, C5, C12, C14, C16, C21, C23]
  threshold: 6.52522e-05
  nominal_max: 4.35015e-05
  nominal_sigma: 1.0868e-05
  ticks: 99045
  sequential: {block_mean: 1.47098e-07, block_sigma: 4.25971e-06, cusum_sigma: 2.12985e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO32
  equations: [C3, C5, C13, C14, C16, C22, C23]
  threshold: 0.0113915
  nominal_max: 0.00759432
  nominal_sigma: 0.00166197
  ticks: 99045
  sequential: {block_mean: -5.53467e-08, block_sigma: 0.000215766, cusum_sigma: 0.000107883, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO36
  equations: [C1, C4, C5, C12, C15, C16, C17, C21]
  threshold: 4.21881e-05
  nominal_max: 2.64042e-05
  nominal_sigma: 7.03136e-06
  ticks: 99045
  sequential: {block_mean: 1.26285e-07, block_sigma: 2.74708e-06, cusum_sigma: 2.59677e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 7.4256e-07, window_limit: 3.30917e-06, blocks: 990}
- id: MSO37
  equations: [C1, C4, C5, C13, C15, C16, C17, C22]
  threshold: 0.0513626
  nominal_max: 0.0342417
  nominal_sigma: 0.00755609
  ticks: 99045
  sequential: {block_mean: -2.01496e-07, block_sigma: 0.000981121, cusum_sigma: 0.000490561, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO38
  equations: [C1, C4, C5, C14, C15, C16, C17, C23]
  threshold: 4.1727e-05
  nominal_max: 2.63073e-05
  nominal_sigma: 6.95449e-06
  ticks: 99045
  sequential: {block_mean: 4.50135e-07, block_sigma: 2.62797e-06, cusum_sigma: 1.31399e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 2.399e-07, window_limit: 1.0691e-06, blocks: 990}
- id: MSO39
  equations: [C3, C4, C5, C12, C15, C16, C17, C21]
  threshold: 4.17356e-05
  nominal_max: 2.56942e-05
  nominal_sigma: 6.95593e-06
  ticks: 99045
  sequential: {block_mean: -1.9542e-07, block_sigma: 2.63156e-06, cusum_sigma: 1.31578e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO40
  equations: [C3, C4, C5, C13, C15, C16, C17, C22]
  threshold: 0.00169208
  nominal_max: 0.00112805
  nominal_sigma: 6.93114e-06
  ticks: 99045
  sequential: {block_mean: -0.00109958, block_sigma: 2.68439e-06, cusum_sigma: 1.34219e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO41
  equations: [C3, C4, C5, C14, C15, C16, C17, C23]
  threshold: 6.78805e-05
  nominal_max: 4.52537e-05
  nominal_sigma: 1.09824e-05
  ticks: 99045
  sequential: {block_mean: 1.0425e-07, block_sigma: 4.278e-06, cusum_sigma: 2.139e-06, cusum_k: 0.5, cusum_h: 13.9304,
    window_sigma: null, window_limit: null, blocks: 990}
- id: MSO42
  equations: [C1, C4, C12, C13, C15, C17, C21, C22]
  threshold: 0.000136402
  nominal_max: 9.0935e-05
  nominal_sigma: 1.53857e-05
  ticks: 99045
  sequential: {block_mean: 1.29674e-08, block_sigma: 6.03949e-06, cusum_sigma: 3.01975e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO48
  equations: [C3, C4, C12, C13, C15, C17, C21, C22]
  threshold: 0.0581804
  nominal_max: 0.0387869
  nominal_sigma: 0.00902397
  ticks: 99045
  sequential: {block_mean: -3.27242e-06, block_sigma: 0.00123077, cusum_sigma: 0.000615386, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: 0.000112354, window_limit: 0.000500697, blocks: 990}
- id: MSO49
  equations: [C3, C4, C12, C14, C15, C17, C21, C23]
  threshold: 0.000188476
  nominal_max: 0.000125651
  nominal_sigma: 7.05579e-06
  ticks: 99045
  sequential: {block_mean: -1.32139e-08, block_sigma: 1.36605e-06, cusum_sigma: 6.83026e-07, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
- id: MSO50
  equations: [C3, C4, C13, C14, C15, C17, C22, C23]
  threshold: 6.51762e-05
  nominal_max: 4.34251e-05
  nominal_sigma: 1.08627e-05
  ticks: 99045
  sequential: {block_mean: 1.96706e-07, block_sigma: 4.29913e-06, cusum_sigma: 2.14956e-06, cusum_k: 0.5,
    cusum_h: 13.9304, window_sigma: null, window_limit: null, blocks: 990}
sequential: {block_s: 10.0, window_s: 300.0, delta: 1.0, mtbfa_h: 10000.0, enabled: true}
monitors:
  method: 'PUS-12 style checks per channel: FROZEN (range over frozen_samples <= lsb), NOISE_HIGH/LOW
    (clipped second-difference variance vs 6 noise_sigma^2, Pearson 3-moment bounds at noise_pfa per window
    = false alarms per hour and side / (3600 rate_hz)), RAIL, OUT_OF_RANGE; verdict after `repeat` equal
    results; noise_sigma = 1.4826 MAD(d)/sqrt(6)'
  channels:
    g1:
      lsb: 0.0
      noise_sigma: 3.161077523172606e-07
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
      noise_sigma: 3.2056241345552016e-07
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
      noise_sigma: 3.1804898252664557e-07
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.7361111111111114e-11
      rail: 0.02
      range: [-1.0, 1.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    phi_u:
      lsb: 0.0
      noise_sigma: 0.000174705703556245
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.7361111111111114e-11
      rail: null
      range: [-1.6, 1.6]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    theta_u:
      lsb: 0.0
      noise_sigma: 0.0001744968793905625
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.7361111111111114e-11
      rail: null
      range: [-1.6, 1.6]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    varpi1:
      lsb: 0.0
      noise_sigma: 0.001997935398027916
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.7361111111111114e-11
      rail: null
      range: [-700.0, 700.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    varpi2:
      lsb: 0.0
      noise_sigma: 0.0019973019893195472
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.7361111111111114e-11
      rail: null
      range: [-700.0, 700.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    varpi3:
      lsb: 0.0
      noise_sigma: 0.0019857537616444227
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.7361111111111114e-11
      rail: null
      range: [-700.0, 700.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
