note: written by spacecraft-fdi select; read by fdi_node, replay and calibrate
model: models/deep_space_probe.yaml
level: system
mode: paper
causality: null
solver: ilp
criterion: strong
optimal: true
detection:
  factor: 2.0
  faults:
    f1:
      full: [ARR4, 13420000.0]
      selected: [ARR4, 13420000.0]
    f2:
      full: [ARR5, 13110000.0]
      selected: [ARR5, 13110000.0]
    f3:
      full: [ARR6, 12520000.0]
      selected: [ARR6, 12520000.0]
    f_phi:
      full: [ARR7, 24440.0]
      selected: [ARR7, 24440.0]
    f_theta:
      full: [ARR8, 24580.0]
      selected: [ARR8, 24580.0]
    f_w1:
      full: [ARR1, 257700.0]
      selected: [ARR1, 257700.0]
    f_w2:
      full: [ARR2, 254400.0]
      selected: [ARR2, 254400.0]
    f_w3:
      full: [ARR3, 250600.0]
      selected: [ARR3, 250600.0]
arrs:
- id: ARR1
  node: varpi1
  equations: [C18, C21]
  faults: [f_w1]
  known: [ux, varpi1]
- id: ARR2
  node: varpi2
  equations: [C19, C22]
  faults: [f_w2]
  known: [uy, varpi2]
- id: ARR3
  node: varpi3
  equations: [C20, C23]
  faults: [f_w3]
  known: [uz, varpi3]
- id: ARR4
  node: wx
  equations: [C1, C2, C3, C12, C21]
  faults: [f1, f2, f3]
  known: [g1, g2, g3, varpi1]
- id: ARR5
  node: wy
  equations: [C1, C2, C3, C13, C22]
  faults: [f1, f2, f3]
  known: [g1, g2, g3, varpi2]
- id: ARR6
  node: wz
  equations: [C1, C2, C3, C14, C23]
  faults: [f1, f2, f3]
  known: [g1, g2, g3, varpi3]
- id: ARR7
  node: phi
  equations: [C1, C3, C4, C15, C17]
  faults: [f1, f3, f_phi]
  known: [g1, g3, phi_u]
- id: ARR8
  node: theta
  equations: [C2, C5, C16]
  faults: [f2, f_theta]
  known: [g2, theta_u]
