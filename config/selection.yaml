note: written by spacecraft-fdi select; read by fdi_node, replay and calibrate
model: models/deep_space_probe.yaml
level: system
mode: paper
causality: null
solver: ilp
criterion: strong
optimal: true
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
