# Nominal sigmas of every usable skewed-gyro MSO (137 of 168), for the fast-detection check of
# test_selection_detection.py (docs/selection.md, "Selection that keeps detection"). Written by
#   spacecraft-fdi calibrate --model config/models/skewed_gyros.yaml --arrs structural \
#       --simulate nominal --seeds 101 --duration 600 --no-sequential --out FILE
# Test data only: the packaged thresholds are config/thresholds/skewed_gyros.yaml.
note: written by spacecraft-fdi calibrate; read by fdi_node and replay
method: threshold = max(margin * max|r|, k_sigma * 1.4826 * MAD(r)) over the valid ticks (after filter
  warm-up) of the nominal recordings
eval_rate_hz: 10.0
filter: {cutoff_hz: 0.1, leak_time_s: 1000.0, order: 3}
margin: 1.5
k_sigma: 6.0
recordings: [simulated nominal seed 101 600 s]
residuals:
- id: MSO1
  equations: [G1, G2, G3, G4]
  threshold: 5.74887e-06
  nominal_max: 2.0364e-06
  nominal_sigma: 9.58145e-07
  ticks: 5809
- id: MSO2
  equations: [G1, G2, G3, D1]
  threshold: 0.000425389
  nominal_max: 0.000201746
  nominal_sigma: 7.08982e-05
  ticks: 5809
- id: MSO3
  equations: [G1, G2, G3, D2]
  threshold: 0.000632106
  nominal_max: 0.00032739
  nominal_sigma: 0.000105351
  ticks: 5809
- id: MSO4
  equations: [G1, G2, G3, D3]
  threshold: 0.00038425
  nominal_max: 0.000233748
  nominal_sigma: 6.40417e-05
  ticks: 5809
- id: MSO5
  equations: [G1, G2, G4, D1]
  threshold: 0.000691209
  nominal_max: 0.000460806
  nominal_sigma: 0.00010957
  ticks: 5809
- id: MSO6
  equations: [G1, G2, G4, D2]
  threshold: 0.000377939
  nominal_max: 0.000202568
  nominal_sigma: 6.29898e-05
  ticks: 5809
- id: MSO7
  equations: [G1, G2, G4, D3]
  threshold: 0.000404735
  nominal_max: 0.000223033
  nominal_sigma: 6.74559e-05
  ticks: 5809
- id: MSO8
  equations: [G1, G3, G4, D1]
  threshold: 0.000425467
  nominal_max: 0.000201753
  nominal_sigma: 7.09111e-05
  ticks: 5809
- id: MSO9
  equations: [G1, G3, G4, D2]
  threshold: 0.000663364
  nominal_max: 0.000308804
  nominal_sigma: 0.000110561
  ticks: 5809
- id: MSO10
  equations: [G1, G3, G4, D3]
  threshold: 0.00038423
  nominal_max: 0.000233748
  nominal_sigma: 6.40383e-05
  ticks: 5809
- id: MSO11
  equations: [G1, G3, S1, K1]
  threshold: 6.33193e-06
  nominal_max: 3.2417e-06
  nominal_sigma: 1.05532e-06
  ticks: 5809
- id: MSO12
  equations: [G1, G3, S3, K3]
  threshold: 2.19054e-05
  nominal_max: 1.27346e-05
  nominal_sigma: 3.65089e-06
  ticks: 5809
- id: MSO13
  equations: [G2, G3, G4, D1]
  threshold: 0.000739847
  nominal_max: 0.000438988
  nominal_sigma: 0.000123308
  ticks: 5809
- id: MSO14
  equations: [G2, G3, G4, D2]
  threshold: 0.000378196
  nominal_max: 0.00020259
  nominal_sigma: 6.30327e-05
  ticks: 5809
- id: MSO15
  equations: [G2, G3, G4, D3]
  threshold: 0.000404729
  nominal_max: 0.000223033
  nominal_sigma: 6.74548e-05
  ticks: 5809
- id: MSO16
  equations: [G2, G4, S2, K2]
  threshold: 6.02397e-06
  nominal_max: 3.74913e-06
  nominal_sigma: 1.00399e-06
  ticks: 5809
- id: MSO17
  equations: [G2, G4, S3, K3]
  threshold: 2.19326e-05
  nominal_max: 1.23223e-05
  nominal_sigma: 3.65543e-06
  ticks: 5809
- id: MSO21
  equations: [G1, G3, D1, D2]
  threshold: 0.000424683
  nominal_max: 0.000201589
  nominal_sigma: 7.07805e-05
  ticks: 5809
- id: MSO22
  equations: [G1, G3, D1, D3]
  threshold: 8.53501e-06
  nominal_max: 5.69001e-06
  nominal_sigma: 9.11665e-07
  ticks: 5809
- id: MSO23
  equations: [G1, G3, D2, D3]
  threshold: 0.000384157
  nominal_max: 0.000233744
  nominal_sigma: 6.40261e-05
  ticks: 5809
- id: MSO30
  equations: [G2, G4, D1, D2]
  threshold: 0.00037894
  nominal_max: 0.000202751
  nominal_sigma: 6.31567e-05
  ticks: 5809
- id: MSO31
  equations: [G2, G4, D1, D3]
  threshold: 0.000404751
  nominal_max: 0.000223042
  nominal_sigma: 6.74584e-05
  ticks: 5809
- id: MSO32
  equations: [G2, G4, D2, D3]
  threshold: 1.07459e-05
  nominal_max: 7.16392e-06
  nominal_sigma: 1.39748e-06
  ticks: 5809
- id: MSO40
  equations: [G1, G2, G3, S2, K2]
  threshold: 7.85328e-06
  nominal_max: 5.15677e-06
  nominal_sigma: 1.30888e-06
  ticks: 5809
- id: MSO41
  equations: [G1, G2, G4, S1, K1]
  threshold: 7.62136e-06
  nominal_max: 4.9793e-06
  nominal_sigma: 1.27023e-06
  ticks: 5809
- id: MSO42
  equations: [G1, G3, G4, S2, K2]
  threshold: 8.94444e-06
  nominal_max: 4.57501e-06
  nominal_sigma: 1.49074e-06
  ticks: 5809
- id: MSO43
  equations: [G2, G3, G4, S1, K1]
  threshold: 9.33585e-06
  nominal_max: 4.08758e-06
  nominal_sigma: 1.55598e-06
  ticks: 5809
- id: MSO44
  equations: [G1, G2, S1, K1, D1]
  threshold: 0.00138506
  nominal_max: 0.000851296
  nominal_sigma: 0.000230843
  ticks: 5809
- id: MSO45
  equations: [G1, G2, S1, K1, D2]
  threshold: 2.30315e-05
  nominal_max: 1.53543e-05
  nominal_sigma: 2.19806e-06
  ticks: 5809
- id: MSO46
  equations: [G1, G2, S1, K1, D3]
  threshold: 0.00140081
  nominal_max: 0.00081986
  nominal_sigma: 0.000233468
  ticks: 5809
- id: MSO47
  equations: [G1, G2, S2, K2, D1]
  threshold: 1.42011e-05
  nominal_max: 9.46743e-06
  nominal_sigma: 1.37953e-06
  ticks: 5809
- id: MSO48
  equations: [G1, G2, S2, K2, D2]
  threshold: 0.00125109
  nominal_max: 0.000834059
  nominal_sigma: 0.00020354
  ticks: 5809
- id: MSO49
  equations: [G1, G2, S2, K2, D3]
  threshold: 0.00143243
  nominal_max: 0.000926177
  nominal_sigma: 0.000238738
  ticks: 5809
- id: MSO50
  equations: [G1, G2, S3, K3, D1]
  threshold: 1.75703e-05
  nominal_max: 1.17135e-05
  nominal_sigma: 2.06748e-06
  ticks: 5809
- id: MSO51
  equations: [G1, G2, S3, K3, D2]
  threshold: 2.67547e-05
  nominal_max: 1.78364e-05
  nominal_sigma: 2.6393e-06
  ticks: 5809
- id: MSO52
  equations: [G1, G2, S3, K3, D3]
  threshold: 0.00571628
  nominal_max: 0.00381085
  nominal_sigma: 0.000926687
  ticks: 5809
- id: MSO53
  equations: [G1, G3, S2, K2, D1]
  threshold: 0.000425496
  nominal_max: 0.000201748
  nominal_sigma: 7.0916e-05
  ticks: 5809
- id: MSO54
  equations: [G1, G3, S2, K2, D2]
  threshold: 2.75523e-05
  nominal_max: 1.83682e-05
  nominal_sigma: 2.72039e-06
  ticks: 5809
- id: MSO55
  equations: [G1, G3, S2, K2, D3]
  threshold: 0.000384262
  nominal_max: 0.000233748
  nominal_sigma: 6.40436e-05
  ticks: 5809
- id: MSO56
  equations: [G1, G4, S1, K1, D1]
  threshold: 0.00138499
  nominal_max: 0.000851337
  nominal_sigma: 0.000230832
  ticks: 5809
- id: MSO57
  equations: [G1, G4, S1, K1, D2]
  threshold: 2.1948e-05
  nominal_max: 1.4632e-05
  nominal_sigma: 2.14179e-06
  ticks: 5809
- id: MSO58
  equations: [G1, G4, S1, K1, D3]
  threshold: 0.00140082
  nominal_max: 0.000819861
  nominal_sigma: 0.00023347
  ticks: 5809
- id: MSO59
  equations: [G1, G4, S2, K2, D1]
  threshold: 1.37501e-05
  nominal_max: 9.16674e-06
  nominal_sigma: 1.25417e-06
  ticks: 5809
- id: MSO60
  equations: [G1, G4, S2, K2, D2]
  threshold: 0.00125103
  nominal_max: 0.000834017
  nominal_sigma: 0.000203634
  ticks: 5809
- id: MSO61
  equations: [G1, G4, S2, K2, D3]
  threshold: 0.00165181
  nominal_max: 0.00110121
  nominal_sigma: 0.000239203
  ticks: 5809
- id: MSO62
  equations: [G1, G4, S3, K3, D1]
  threshold: 1.75713e-05
  nominal_max: 1.17142e-05
  nominal_sigma: 2.06849e-06
  ticks: 5809
- id: MSO63
  equations: [G1, G4, S3, K3, D2]
  threshold: 2.72085e-05
  nominal_max: 1.8139e-05
  nominal_sigma: 2.68987e-06
  ticks: 5809
- id: MSO64
  equations: [G1, G4, S3, K3, D3]
  threshold: 0.00571628
  nominal_max: 0.00381085
  nominal_sigma: 0.000926689
  ticks: 5809
- id: MSO65
  equations: [G1, S1, S3, K1, K3]
  threshold: 1.11613e-05
  nominal_max: 5.45474e-06
  nominal_sigma: 1.86022e-06
  ticks: 5809
- id: MSO66
  equations: [G2, G3, S1, K1, D1]
  threshold: 0.00138507
  nominal_max: 0.000851309
  nominal_sigma: 0.000230844
  ticks: 5809
- id: MSO67
  equations: [G2, G3, S1, K1, D2]
  threshold: 2.25966e-05
  nominal_max: 1.50644e-05
  nominal_sigma: 2.46499e-06
  ticks: 5809
- id: MSO68
  equations: [G2, G3, S1, K1, D3]
  threshold: 0.00146372
  nominal_max: 0.000948745
  nominal_sigma: 0.000243953
  ticks: 5809
- id: MSO69
  equations: [G2, G3, S2, K2, D1]
  threshold: 1.54872e-05
  nominal_max: 1.03248e-05
  nominal_sigma: 1.31463e-06
  ticks: 5809
- id: MSO70
  equations: [G2, G3, S2, K2, D2]
  threshold: 0.00125101
  nominal_max: 0.000834009
  nominal_sigma: 0.000203614
  ticks: 5809
- id: MSO71
  equations: [G2, G3, S2, K2, D3]
  threshold: 0.00143242
  nominal_max: 0.000926176
  nominal_sigma: 0.000238737
  ticks: 5809
- id: MSO72
  equations: [G2, G3, S3, K3, D1]
  threshold: 1.89909e-05
  nominal_max: 1.26606e-05
  nominal_sigma: 2.20699e-06
  ticks: 5809
- id: MSO73
  equations: [G2, G3, S3, K3, D2]
  threshold: 2.67514e-05
  nominal_max: 1.78343e-05
  nominal_sigma: 2.63744e-06
  ticks: 5809
- id: MSO74
  equations: [G2, G3, S3, K3, D3]
  threshold: 0.00571628
  nominal_max: 0.00381085
  nominal_sigma: 0.000926685
  ticks: 5809
- id: MSO75
  equations: [G2, G4, S1, K1, D1]
  threshold: 1.62218e-05
  nominal_max: 1.08145e-05
  nominal_sigma: 1.62151e-06
  ticks: 5809
- id: MSO76
  equations: [G2, G4, S1, K1, D2]
  threshold: 0.000377974
  nominal_max: 0.00020257
  nominal_sigma: 6.29956e-05
  ticks: 5809
- id: MSO77
  equations: [G2, G4, S1, K1, D3]
  threshold: 0.000404776
  nominal_max: 0.000223033
  nominal_sigma: 6.74627e-05
  ticks: 5809
- id: MSO78
  equations: [G2, S2, S3, K2, K3]
  threshold: 1.1295e-05
  nominal_max: 5.89672e-06
  nominal_sigma: 1.8825e-06
  ticks: 5809
- id: MSO79
  equations: [G3, G4, S1, K1, D1]
  threshold: 0.00138497
  nominal_max: 0.000851321
  nominal_sigma: 0.000230828
  ticks: 5809
- id: MSO80
  equations: [G3, G4, S1, K1, D2]
  threshold: 2.3678e-05
  nominal_max: 1.57853e-05
  nominal_sigma: 2.16951e-06
  ticks: 5809
- id: MSO81
  equations: [G3, G4, S1, K1, D3]
  threshold: 0.00146371
  nominal_max: 0.000948743
  nominal_sigma: 0.000243952
  ticks: 5809
- id: MSO82
  equations: [G3, G4, S2, K2, D1]
  threshold: 1.43401e-05
  nominal_max: 9.56006e-06
  nominal_sigma: 1.50606e-06
  ticks: 5809
- id: MSO83
  equations: [G3, G4, S2, K2, D2]
  threshold: 0.00125105
  nominal_max: 0.000834031
  nominal_sigma: 0.000203569
  ticks: 5809
- id: MSO84
  equations: [G3, G4, S2, K2, D3]
  threshold: 0.00165181
  nominal_max: 0.00110121
  nominal_sigma: 0.000239209
  ticks: 5809
- id: MSO85
  equations: [G3, G4, S3, K3, D1]
  threshold: 1.89929e-05
  nominal_max: 1.26619e-05
  nominal_sigma: 2.20652e-06
  ticks: 5809
- id: MSO86
  equations: [G3, G4, S3, K3, D2]
  threshold: 2.72012e-05
  nominal_max: 1.81341e-05
  nominal_sigma: 2.68923e-06
  ticks: 5809
- id: MSO87
  equations: [G3, G4, S3, K3, D3]
  threshold: 0.00571628
  nominal_max: 0.00381085
  nominal_sigma: 0.000926686
  ticks: 5809
- id: MSO88
  equations: [G3, S1, S3, K1, K3]
  threshold: 1.18263e-05
  nominal_max: 7.28899e-06
  nominal_sigma: 1.97105e-06
  ticks: 5809
- id: MSO89
  equations: [G4, S2, S3, K2, K3]
  threshold: 1.15445e-05
  nominal_max: 6.63947e-06
  nominal_sigma: 1.92408e-06
  ticks: 5809
- id: MSO90
  equations: [G1, S1, K1, D1, D2]
  threshold: 0.00138547
  nominal_max: 0.000851082
  nominal_sigma: 0.000230912
  ticks: 5809
- id: MSO91
  equations: [G1, S1, K1, D1, D3]
  threshold: 6.14962e-06
  nominal_max: 4.09975e-06
  nominal_sigma: 6.86966e-07
  ticks: 5809
- id: MSO92
  equations: [G1, S1, K1, D2, D3]
  threshold: 0.0014006
  nominal_max: 0.000819858
  nominal_sigma: 0.000233433
  ticks: 5809
- id: MSO96
  equations: [G1, S3, K3, D1, D2]
  threshold: 0.00649378
  nominal_max: 0.00432919
  nominal_sigma: 0.000977213
  ticks: 5809
- id: MSO97
  equations: [G1, S3, K3, D1, D3]
  threshold: 4.7623e-05
  nominal_max: 3.17487e-05
  nominal_sigma: 5.31586e-06
  ticks: 5809
- id: MSO98
  equations: [G1, S3, K3, D2, D3]
  threshold: 0.00571628
  nominal_max: 0.00381086
  nominal_sigma: 0.000926651
  ticks: 5809
- id: MSO102
  equations: [G2, S2, K2, D1, D2]
  threshold: 0.00125129
  nominal_max: 0.000834192
  nominal_sigma: 0.000203499
  ticks: 5809
- id: MSO103
  equations: [G2, S2, K2, D1, D3]
  threshold: 0.00143253
  nominal_max: 0.000926161
  nominal_sigma: 0.000238755
  ticks: 5809
- id: MSO104
  equations: [G2, S2, K2, D2, D3]
  threshold: 1.13128e-05
  nominal_max: 7.54187e-06
  nominal_sigma: 1.03998e-06
  ticks: 5809
- id: MSO105
  equations: [G2, S3, K3, D1, D2]
  threshold: 0.0053103
  nominal_max: 0.00351666
  nominal_sigma: 0.00088505
  ticks: 5809
- id: MSO106
  equations: [G2, S3, K3, D1, D3]
  threshold: 0.00571628
  nominal_max: 0.00381085
  nominal_sigma: 0.000926649
  ticks: 5809
- id: MSO107
  equations: [G2, S3, K3, D2, D3]
  threshold: 6.09483e-05
  nominal_max: 4.06322e-05
  nominal_sigma: 8.12784e-06
  ticks: 5809
- id: MSO108
  equations: [G3, S1, K1, D1, D2]
  threshold: 0.00138551
  nominal_max: 0.00085108
  nominal_sigma: 0.000230919
  ticks: 5809
- id: MSO109
  equations: [G3, S1, K1, D1, D3]
  threshold: 6.6675e-06
  nominal_max: 4.445e-06
  nominal_sigma: 6.97577e-07
  ticks: 5809
- id: MSO110
  equations: [G3, S1, K1, D2, D3]
  threshold: 0.00146345
  nominal_max: 0.000948772
  nominal_sigma: 0.000243909
  ticks: 5809
- id: MSO114
  equations: [G3, S3, K3, D1, D2]
  threshold: 0.00628513
  nominal_max: 0.00419009
  nominal_sigma: 0.00100315
  ticks: 5809
- id: MSO115
  equations: [G3, S3, K3, D1, D3]
  threshold: 4.1294e-05
  nominal_max: 2.75293e-05
  nominal_sigma: 5.4595e-06
  ticks: 5809
- id: MSO116
  equations: [G3, S3, K3, D2, D3]
  threshold: 0.00571628
  nominal_max: 0.00381085
  nominal_sigma: 0.000926646
  ticks: 5809
- id: MSO120
  equations: [G4, S2, K2, D1, D2]
  threshold: 0.00125128
  nominal_max: 0.000834184
  nominal_sigma: 0.000203485
  ticks: 5809
- id: MSO121
  equations: [G4, S2, K2, D1, D3]
  threshold: 0.00165182
  nominal_max: 0.00110122
  nominal_sigma: 0.00023925
  ticks: 5809
- id: MSO122
  equations: [G4, S2, K2, D2, D3]
  threshold: 9.43815e-06
  nominal_max: 6.2921e-06
  nominal_sigma: 1.03896e-06
  ticks: 5809
- id: MSO123
  equations: [G4, S3, K3, D1, D2]
  threshold: 0.00534187
  nominal_max: 0.00354618
  nominal_sigma: 0.000890312
  ticks: 5809
- id: MSO124
  equations: [G4, S3, K3, D1, D3]
  threshold: 0.00571628
  nominal_max: 0.00381085
  nominal_sigma: 0.000926652
  ticks: 5809
- id: MSO125
  equations: [G4, S3, K3, D2, D3]
  threshold: 6.73533e-05
  nominal_max: 4.49022e-05
  nominal_sigma: 8.02368e-06
  ticks: 5809
- id: MSO129
  equations: [G1, G2, S1, S2, K1, K2]
  threshold: 4.80476e-06
  nominal_max: 3.09176e-06
  nominal_sigma: 8.00794e-07
  ticks: 5809
- id: MSO130
  equations: [G1, G4, S1, S2, K1, K2]
  threshold: 4.60026e-06
  nominal_max: 2.96149e-06
  nominal_sigma: 7.66711e-07
  ticks: 5809
- id: MSO131
  equations: [G2, G3, S1, S2, K1, K2]
  threshold: 5.35544e-06
  nominal_max: 2.79223e-06
  nominal_sigma: 8.92573e-07
  ticks: 5809
- id: MSO132
  equations: [G3, G4, S1, S2, K1, K2]
  threshold: 5.54313e-06
  nominal_max: 2.85046e-06
  nominal_sigma: 9.23855e-07
  ticks: 5809
- id: MSO133
  equations: [G1, S1, S2, K1, K2, D1]
  threshold: 0.0013852
  nominal_max: 0.000851309
  nominal_sigma: 0.000230867
  ticks: 5809
- id: MSO134
  equations: [G1, S1, S2, K1, K2, D2]
  threshold: 2.75526e-05
  nominal_max: 1.83684e-05
  nominal_sigma: 2.71998e-06
  ticks: 5809
- id: MSO135
  equations: [G1, S1, S2, K1, K2, D3]
  threshold: 2.65068e-05
  nominal_max: 1.76712e-05
  nominal_sigma: 2.59883e-06
  ticks: 5809
- id: MSO136
  equations: [G1, S2, S3, K2, K3, D1]
  threshold: 1.75711e-05
  nominal_max: 1.17141e-05
  nominal_sigma: 2.0671e-06
  ticks: 5809
- id: MSO137
  equations: [G1, S2, S3, K2, K3, D2]
  threshold: 2.75535e-05
  nominal_max: 1.8369e-05
  nominal_sigma: 2.72136e-06
  ticks: 5809
- id: MSO138
  equations: [G1, S2, S3, K2, K3, D3]
  threshold: 0.00571628
  nominal_max: 0.00381085
  nominal_sigma: 0.000926688
  ticks: 5809
- id: MSO139
  equations: [G2, S1, S2, K1, K2, D1]
  threshold: 1.62218e-05
  nominal_max: 1.08146e-05
  nominal_sigma: 1.62042e-06
  ticks: 5809
- id: MSO140
  equations: [G2, S1, S2, K1, K2, D2]
  threshold: 0.00125102
  nominal_max: 0.000834013
  nominal_sigma: 0.000203577
  ticks: 5809
- id: MSO141
  equations: [G2, S1, S2, K1, K2, D3]
  threshold: 2.81941e-05
  nominal_max: 1.8796e-05
  nominal_sigma: 3.03252e-06
  ticks: 5809
- id: MSO142
  equations: [G2, S1, S3, K1, K3, D1]
  threshold: 1.62213e-05
  nominal_max: 1.08142e-05
  nominal_sigma: 1.62139e-06
  ticks: 5809
- id: MSO143
  equations: [G2, S1, S3, K1, K3, D2]
  threshold: 2.67534e-05
  nominal_max: 1.78356e-05
  nominal_sigma: 2.63831e-06
  ticks: 5809
- id: MSO144
  equations: [G2, S1, S3, K1, K3, D3]
  threshold: 0.00571628
  nominal_max: 0.00381085
  nominal_sigma: 0.000926687
  ticks: 5809
- id: MSO145
  equations: [G3, S1, S2, K1, K2, D1]
  threshold: 0.00138527
  nominal_max: 0.000851308
  nominal_sigma: 0.000230878
  ticks: 5809
- id: MSO146
  equations: [G3, S1, S2, K1, K2, D2]
  threshold: 2.75531e-05
  nominal_max: 1.83687e-05
  nominal_sigma: 2.72026e-06
  ticks: 5809
- id: MSO147
  equations: [G3, S1, S2, K1, K2, D3]
  threshold: 2.83694e-05
  nominal_max: 1.8913e-05
  nominal_sigma: 2.97249e-06
  ticks: 5809
- id: MSO148
  equations: [G3, S2, S3, K2, K3, D1]
  threshold: 1.89916e-05
  nominal_max: 1.26611e-05
  nominal_sigma: 2.20634e-06
  ticks: 5809
- id: MSO149
  equations: [G3, S2, S3, K2, K3, D2]
  threshold: 2.75504e-05
  nominal_max: 1.8367e-05
  nominal_sigma: 2.72165e-06
  ticks: 5809
- id: MSO150
  equations: [G3, S2, S3, K2, K3, D3]
  threshold: 0.00571628
  nominal_max: 0.00381085
  nominal_sigma: 0.000926686
  ticks: 5809
- id: MSO151
  equations: [G4, S1, S2, K1, K2, D1]
  threshold: 1.62222e-05
  nominal_max: 1.08148e-05
  nominal_sigma: 1.62114e-06
  ticks: 5809
- id: MSO152
  equations: [G4, S1, S2, K1, K2, D2]
  threshold: 0.001251
  nominal_max: 0.000834002
  nominal_sigma: 0.000203564
  ticks: 5809
- id: MSO153
  equations: [G4, S1, S2, K1, K2, D3]
  threshold: 2.72064e-05
  nominal_max: 1.81376e-05
  nominal_sigma: 2.74286e-06
  ticks: 5809
- id: MSO154
  equations: [G4, S1, S3, K1, K3, D1]
  threshold: 1.62224e-05
  nominal_max: 1.08149e-05
  nominal_sigma: 1.62122e-06
  ticks: 5809
- id: MSO155
  equations: [G4, S1, S3, K1, K3, D2]
  threshold: 2.72033e-05
  nominal_max: 1.81355e-05
  nominal_sigma: 2.68969e-06
  ticks: 5809
- id: MSO156
  equations: [G4, S1, S3, K1, K3, D3]
  threshold: 0.00571628
  nominal_max: 0.00381085
  nominal_sigma: 0.000926688
  ticks: 5809
- id: MSO157
  equations: [S1, S2, K1, K2, D1, D2]
  threshold: 4.97431e-06
  nominal_max: 3.3162e-06
  nominal_sigma: 5.63447e-07
  ticks: 5809
- id: MSO158
  equations: [S1, S2, K1, K2, D1, D3]
  threshold: 0.00138617
  nominal_max: 0.000851293
  nominal_sigma: 0.000231028
  ticks: 5809
- id: MSO159
  equations: [S1, S2, K1, K2, D2, D3]
  threshold: 0.00125085
  nominal_max: 0.0008339
  nominal_sigma: 0.000203701
  ticks: 5809
- id: MSO160
  equations: [S1, S3, K1, K3, D1, D2]
  threshold: 0.00138543
  nominal_max: 0.000851085
  nominal_sigma: 0.000230906
  ticks: 5809
- id: MSO161
  equations: [S1, S3, K1, K3, D1, D3]
  threshold: 3.18097e-05
  nominal_max: 2.12064e-05
  nominal_sigma: 4.11076e-06
  ticks: 5809
- id: MSO162
  equations: [S1, S3, K1, K3, D2, D3]
  threshold: 0.00571628
  nominal_max: 0.00381085
  nominal_sigma: 0.000926652
  ticks: 5809
- id: MSO163
  equations: [S2, S3, K2, K3, D1, D2]
  threshold: 0.00125125
  nominal_max: 0.000834165
  nominal_sigma: 0.00020346
  ticks: 5809
- id: MSO164
  equations: [S2, S3, K2, K3, D1, D3]
  threshold: 0.00571628
  nominal_max: 0.00381085
  nominal_sigma: 0.000926652
  ticks: 5809
- id: MSO165
  equations: [S2, S3, K2, K3, D2, D3]
  threshold: 4.76037e-05
  nominal_max: 3.17358e-05
  nominal_sigma: 6.15411e-06
  ticks: 5809
- id: MSO166
  equations: [S1, S2, S3, K1, K2, K3, D1]
  threshold: 1.62221e-05
  nominal_max: 1.08147e-05
  nominal_sigma: 1.6206e-06
  ticks: 5809
- id: MSO167
  equations: [S1, S2, S3, K1, K2, K3, D2]
  threshold: 2.75526e-05
  nominal_max: 1.83684e-05
  nominal_sigma: 2.72023e-06
  ticks: 5809
- id: MSO168
  equations: [S1, S2, S3, K1, K2, K3, D3]
  threshold: 5.24115e-05
  nominal_max: 3.4941e-05
  nominal_sigma: 5.59322e-06
  ticks: 5809
monitors:
  method: 'PUS-12 style checks per channel: FROZEN (range over frozen_samples <= lsb), NOISE_HIGH/LOW
    (clipped second-difference variance vs 6 noise_sigma^2, Pearson 3-moment bounds at noise_pfa per window),
    RAIL, OUT_OF_RANGE; verdict after `repeat` equal results; noise_sigma = 1.4826 MAD(d)/sqrt(6)'
  channels:
    g1:
      lsb: 0.0
      noise_sigma: 4.767957378329881e-06
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.0e-07
      rail: 0.02
      range: [-1.0, 1.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    g2:
      lsb: 0.0
      noise_sigma: 4.521101743035755e-06
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.0e-07
      rail: 0.02
      range: [-1.0, 1.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    g3:
      lsb: 0.0
      noise_sigma: 4.6212891510429304e-06
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.0e-07
      rail: 0.02
      range: [-1.0, 1.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    g4:
      lsb: 0.0
      noise_sigma: 4.63808643154918e-06
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.0e-07
      rail: 0.02
      range: [-1.0, 1.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    q_x:
      lsb: 0.0
      noise_sigma: 6.064076569754482e-06
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.0e-07
      rail: null
      range: [-1.0, 1.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    q_y:
      lsb: 0.0
      noise_sigma: 6.013047449182173e-06
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.0e-07
      rail: null
      range: [-1.0, 1.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
    q_z:
      lsb: 0.0
      noise_sigma: 3.6063942946989313e-05
      frozen_samples: 50
      noise_window: 300
      noise_pfa: 1.0e-07
      rail: null
      range: [-1.0, 1.0]
      repeat: 3
      flat_samples: 5
      flat_fraction: 0.9
      noise_clip: 4.0
