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
    f_Ta: {given_up: its strong residual(s) MSO1 MSO2 MSO6 are not rated (no thresholds
        file for the model; calibrate them for a complete check)}
    f_Tb: {given_up: its strong residual(s) MSO1 MSO3 MSO7 are not rated (no thresholds
        file for the model; calibrate them for a complete check)}
    f_Tr: {given_up: its strong residual(s) MSO6 MSO7 MSO12 MSO13 are not rated (no
        thresholds file for the model; calibrate them for a complete check)}
    f_I: {given_up: its strong residual(s) MSO4 MSO5 MSO11 MSO14 are not rated (no
        thresholds file for the model; calibrate them for a complete check)}
    f_h: {given_up: its strong residual(s) MSO6 MSO7 MSO10 MSO12 MSO13 MSO17 are not
        rated (no thresholds file for the model; calibrate them for a complete check)}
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
