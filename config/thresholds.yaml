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
- id: ARR17
  equations: [C1, C2, C3, C12, C13, C21, C22]
  threshold: 9.12223e-05
  nominal_max: 6.05592e-05
  nominal_sigma: 1.52037e-05
  ticks: 99045
- id: ARR18
  equations: [C1, C2, C3, C12, C14, C21, C23]
  threshold: 9.12223e-05
  nominal_max: 6.05592e-05
  nominal_sigma: 1.52037e-05
  ticks: 99045
- id: ARR19
  equations: [C1, C2, C3, C13, C14, C22, C23]
  threshold: 8.56561e-05
  nominal_max: 5.71041e-05
  nominal_sigma: 1.29678e-05
  ticks: 99045
- id: ARR22
  equations: [C1, C2, C3, C4, C12, C15, C17, C21]
  threshold: 9.12223e-05
  nominal_max: 6.05592e-05
  nominal_sigma: 1.52037e-05
  ticks: 99045
- id: ARR23
  equations: [C1, C2, C3, C4, C14, C15, C17, C23]
  threshold: 6.51886e-05
  nominal_max: 4.33357e-05
  nominal_sigma: 1.08648e-05
  ticks: 99045
- id: ARR24
  equations: [C1, C2, C3, C12, C13, C14, C21, C22, C23]
  threshold: 9.12223e-05
  nominal_max: 6.05592e-05
  nominal_sigma: 1.52037e-05
  ticks: 99045
- id: ARR25
  equations: [C1, C2, C3, C4, C12, C14, C15, C17, C21, C23]
  threshold: 9.12223e-05
  nominal_max: 6.05592e-05
  nominal_sigma: 1.52037e-05
  ticks: 99045
- id: ARR1
  equations: [C18, C21]
  threshold: 2.32945e-05
  nominal_max: 1.42058e-05
  nominal_sigma: 3.88242e-06
  ticks: 99045
- id: ARR2
  equations: [C19, C22]
  threshold: 2.42039e-05
  nominal_max: 1.61359e-05
  nominal_sigma: 3.93132e-06
  ticks: 99045
- id: ARR3
  equations: [C20, C23]
  threshold: 2.43682e-05
  nominal_max: 1.62455e-05
  nominal_sigma: 3.99019e-06
  ticks: 99045
- id: MSO1
  equations: [C18]
  threshold: 2.32945e-05
  nominal_max: 1.42058e-05
  nominal_sigma: 3.88242e-06
  ticks: 99045
- id: MSO2
  equations: [C19]
  threshold: 2.42039e-05
  nominal_max: 1.61359e-05
  nominal_sigma: 3.93132e-06
  ticks: 99045
- id: MSO3
  equations: [C20]
  threshold: 2.43682e-05
  nominal_max: 1.62455e-05
  nominal_sigma: 3.99019e-06
  ticks: 99045
- id: MSO4
  equations: [C2, C5, C16]
  threshold: 4.26165e-05
  nominal_max: 2.8411e-05
  nominal_sigma: 6.91987e-06
  ticks: 99045
- id: MSO5
  equations: [C1, C2, C3, C12, C21]
  threshold: 9.12223e-05
  nominal_max: 6.05592e-05
  nominal_sigma: 1.52037e-05
  ticks: 99045
- id: MSO6
  equations: [C1, C2, C3, C13, C22]
  threshold: 8.56561e-05
  nominal_max: 5.71041e-05
  nominal_sigma: 1.29678e-05
  ticks: 99045
- id: MSO7
  equations: [C1, C2, C3, C14, C23]
  threshold: 6.51886e-05
  nominal_max: 4.33357e-05
  nominal_sigma: 1.08648e-05
  ticks: 99045
- id: MSO8
  equations: [C1, C3, C4, C15, C17]
  threshold: 4.17471e-05
  nominal_max: 2.63692e-05
  nominal_sigma: 6.95785e-06
  ticks: 99045
- id: MSO9
  equations: [C1, C3, C5, C12, C16, C21]
  threshold: 9.12224e-05
  nominal_max: 6.0559e-05
  nominal_sigma: 1.52037e-05
  ticks: 99045
- id: MSO10
  equations: [C1, C3, C5, C13, C16, C22]
  threshold: 0.00169208
  nominal_max: 0.00112805
  nominal_sigma: 6.93114e-06
  ticks: 99045
- id: MSO11
  equations: [C1, C3, C5, C14, C16, C23]
  threshold: 6.51826e-05
  nominal_max: 4.33367e-05
  nominal_sigma: 1.08638e-05
  ticks: 99045
- id: MSO12
  equations: [C1, C2, C12, C13, C21, C22]
  threshold: 1.88561e-05
  nominal_max: 1.25707e-05
  nominal_sigma: 2.85068e-06
  ticks: 99045
- id: MSO13
  equations: [C1, C2, C12, C14, C21, C23]
  threshold: 9.12248e-05
  nominal_max: 6.05615e-05
  nominal_sigma: 1.52041e-05
  ticks: 99045
- id: MSO14
  equations: [C1, C2, C13, C14, C22, C23]
  threshold: 8.56561e-05
  nominal_max: 5.71041e-05
  nominal_sigma: 1.29678e-05
  ticks: 99045
- id: MSO15
  equations: [C1, C3, C12, C13, C21, C22]
  threshold: 9.12422e-05
  nominal_max: 6.05703e-05
  nominal_sigma: 1.5207e-05
  ticks: 99045
- id: MSO16
  equations: [C1, C3, C12, C14, C21, C23]
  threshold: 2.38374e-07
  nominal_max: 1.58916e-07
  nominal_sigma: 1.05678e-09
  ticks: 99045
- id: MSO17
  equations: [C1, C3, C13, C14, C22, C23]
  threshold: 6.51765e-05
  nominal_max: 4.34241e-05
  nominal_sigma: 1.08627e-05
  ticks: 99045
- id: MSO18
  equations: [C2, C3, C12, C13, C21, C22]
  threshold: 8.56561e-05
  nominal_max: 5.71041e-05
  nominal_sigma: 1.29678e-05
  ticks: 99045
- id: MSO19
  equations: [C2, C3, C12, C14, C21, C23]
  threshold: 6.52535e-05
  nominal_max: 4.35024e-05
  nominal_sigma: 1.08682e-05
  ticks: 99045
- id: MSO20
  equations: [C2, C3, C13, C14, C22, C23]
  threshold: 1.88564e-05
  nominal_max: 1.25709e-05
  nominal_sigma: 2.85178e-06
  ticks: 99045
- id: MSO21
  equations: [C1, C2, C4, C12, C15, C17, C21]
  threshold: 4.2174e-05
  nominal_max: 2.63915e-05
  nominal_sigma: 7.029e-06
  ticks: 99045
- id: MSO22
  equations: [C1, C2, C4, C13, C15, C17, C22]
  threshold: 1.99443
  nominal_max: 1.32962
  nominal_sigma: 0.133244
  ticks: 99045
- id: MSO23
  equations: [C1, C2, C4, C14, C15, C17, C23]
  threshold: 4.1727e-05
  nominal_max: 2.63072e-05
  nominal_sigma: 6.9545e-06
  ticks: 99045
- id: MSO24
  equations: [C2, C3, C4, C12, C15, C17, C21]
  threshold: 4.17355e-05
  nominal_max: 2.56942e-05
  nominal_sigma: 6.95592e-06
  ticks: 99045
- id: MSO25
  equations: [C2, C3, C4, C13, C15, C17, C22]
  threshold: 8.56561e-05
  nominal_max: 5.71041e-05
  nominal_sigma: 1.29678e-05
  ticks: 99045
- id: MSO26
  equations: [C2, C3, C4, C14, C15, C17, C23]
  threshold: 6.79153e-05
  nominal_max: 4.52769e-05
  nominal_sigma: 1.09838e-05
  ticks: 99045
- id: MSO27
  equations: [C1, C5, C12, C13, C16, C21, C22]
  threshold: 0.0113915
  nominal_max: 0.00759432
  nominal_sigma: 0.00166197
  ticks: 99045
- id: MSO28
  equations: [C1, C5, C12, C14, C16, C21, C23]
  threshold: 9.12244e-05
  nominal_max: 6.05614e-05
  nominal_sigma: 1.52041e-05
  ticks: 99045
- id: MSO29
  equations: [C1, C5, C13, C14, C16, C22, C23]
  threshold: 0.0513615
  nominal_max: 0.034241
  nominal_sigma: 0.00755697
  ticks: 99045
- id: MSO30
  equations: [C3, C5, C12, C13, C16, C21, C22]
  threshold: 0.0513615
  nominal_max: 0.034241
  nominal_sigma: 0.00755697
  ticks: 99045
- id: MSO31
  equations: [C3, C5, C12, C14, C16, C21, C23]
  threshold: 6.52522e-05
  nominal_max: 4.35015e-05
  nominal_sigma: 1.0868e-05
  ticks: 99045
- id: MSO32
  equations: [C3, C5, C13, C14, C16, C22, C23]
  threshold: 0.0113915
  nominal_max: 0.00759432
  nominal_sigma: 0.00166197
  ticks: 99045
- id: MSO36
  equations: [C1, C4, C5, C12, C15, C16, C17, C21]
  threshold: 4.21881e-05
  nominal_max: 2.64042e-05
  nominal_sigma: 7.03136e-06
  ticks: 99045
- id: MSO37
  equations: [C1, C4, C5, C13, C15, C16, C17, C22]
  threshold: 0.0513626
  nominal_max: 0.0342417
  nominal_sigma: 0.00755609
  ticks: 99045
- id: MSO38
  equations: [C1, C4, C5, C14, C15, C16, C17, C23]
  threshold: 4.1727e-05
  nominal_max: 2.63073e-05
  nominal_sigma: 6.95449e-06
  ticks: 99045
- id: MSO39
  equations: [C3, C4, C5, C12, C15, C16, C17, C21]
  threshold: 4.17356e-05
  nominal_max: 2.56942e-05
  nominal_sigma: 6.95593e-06
  ticks: 99045
- id: MSO40
  equations: [C3, C4, C5, C13, C15, C16, C17, C22]
  threshold: 0.00169208
  nominal_max: 0.00112805
  nominal_sigma: 6.93114e-06
  ticks: 99045
- id: MSO41
  equations: [C3, C4, C5, C14, C15, C16, C17, C23]
  threshold: 6.78805e-05
  nominal_max: 4.52537e-05
  nominal_sigma: 1.09824e-05
  ticks: 99045
- id: MSO42
  equations: [C1, C4, C12, C13, C15, C17, C21, C22]
  threshold: 0.000136402
  nominal_max: 9.0935e-05
  nominal_sigma: 1.53857e-05
  ticks: 99045
- id: MSO48
  equations: [C3, C4, C12, C13, C15, C17, C21, C22]
  threshold: 0.0581804
  nominal_max: 0.0387869
  nominal_sigma: 0.00902397
  ticks: 99045
- id: MSO49
  equations: [C3, C4, C12, C14, C15, C17, C21, C23]
  threshold: 0.000188476
  nominal_max: 0.000125651
  nominal_sigma: 7.05579e-06
  ticks: 99045
- id: MSO50
  equations: [C3, C4, C13, C14, C15, C17, C22, C23]
  threshold: 6.51762e-05
  nominal_max: 4.34251e-05
  nominal_sigma: 1.08627e-05
  ticks: 99045
