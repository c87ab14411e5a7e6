note: written by spacecraft-fdi select; read by fdi_node, replay and calibrate
model: ../models/thermal_loop.yaml
level: system
mode: structural
causality: mixed
solver: ilp
criterion: strong
optimal: true
detection:
  factor: 2.0
  faults:
    f_Ta:
      full: [MSO1, 105.2]
      selected: [MSO1, 105.2]
      unrated: 1
    f_Tb:
      full: [MSO1, 105.2]
      selected: [MSO1, 105.2]
      unrated: 1
    f_Tr:
      full: [MSO7, 0.4598]
      selected: [MSO7, 0.4598]
      unrated: 2
    f_I:
      full: [MSO4, 3218.0]
      selected: [MSO4, 3218.0]
      unrated: 2
    f_h:
      full: [MSO7, 0.4598]
      selected: [MSO7, 0.4598]
      unrated: 4
arrs:
- id: MSO1
  node: null
  equations: [S1, S2]
  faults: [f_Ta, f_Tb]
  known: [y_Ta, y_Tb]
- id: MSO2
  node: null
  equations: [N2, N3, S1, S3]
  faults: [f_Ta, f_Tr]
  known: [y_Ta, y_Tr]
- id: MSO4
  node: null
  equations: [H1, H2, H3, S1, S4]
  faults: [f_Ta, f_I]
  known: [y_Ta, y_I, u_d, V_bus]
- id: MSO5
  node: null
  equations: [H1, H2, H3, S2, S4]
  faults: [f_Tb, f_I]
  known: [y_Tb, y_I, u_d, V_bus]
- id: MSO7
  node: null
  equations: [H4, N1, S2, S3, S4]
  faults: [f_Tb, f_Tr, f_I, f_h]
  known: [y_Tb, y_Tr, y_I, V_bus]
- id: MSO12
  node: null
  equations: [H1, H2, H3, H4, N1, S1, S3]
  faults: [f_Ta, f_Tr, f_h]
  known: [y_Ta, y_Tr, u_d, V_bus]
