note: written by spacecraft-fdi select; read by fdi_node, replay and calibrate
model: ../models/skewed_gyros.yaml
level: system
mode: structural
causality: mixed
solver: ilp
criterion: strong
optimal: true
arrs:
- id: MSO3
  node: null
  equations: [G1, G2, G3, D2]
  faults: [f_g1, f_g2, f_g3, f_ay]
  known: [g1, g2, g3, uy]
- id: MSO5
  node: null
  equations: [G1, G2, G4, D1]
  faults: [f_g1, f_g2, f_g4, f_ax]
  known: [g1, g2, g4, ux]
- id: MSO17
  node: null
  equations: [G2, G4, S3, K3]
  faults: [f_g2, f_g4, f_stz]
  known: [g2, g4, q_z]
- id: MSO23
  node: null
  equations: [G1, G3, D2, D3]
  faults: [f_g1, f_g3, f_ay, f_az]
  known: [g1, g3, uy, uz]
- id: MSO31
  node: null
  equations: [G2, G4, D1, D3]
  faults: [f_g2, f_g4, f_ax, f_az]
  known: [g2, g4, ux, uz]
- id: MSO65
  node: null
  equations: [G1, S1, S3, K1, K3]
  faults: [f_g1, f_stx, f_stz]
  known: [g1, q_x, q_z]
- id: MSO114
  node: null
  equations: [G3, S3, K3, D1, D2]
  faults: [f_g3, f_stz, f_ax, f_ay]
  known: [g3, q_z, ux, uy]
- id: MSO132
  node: null
  equations: [G3, G4, S1, S2, K1, K2]
  faults: [f_g3, f_g4, f_stx, f_sty]
  known: [g3, g4, q_x, q_y]
- id: MSO163
  node: null
  equations: [S2, S3, K2, K3, D1, D2]
  faults: [f_sty, f_stz, f_ax, f_ay]
  known: [q_y, q_z, ux, uy]
