# Plausibility ranges and signal-level monitor settings per model signal (SI units), read by
# fdi_node, replay and calibrate (FdiConfig.limits). Format: spacecraft_fdi/detection/limits.py
# and docs/detection.md. A sample outside its range is INVALID (never filtered, counted).
note: ranges are the units' physical ranges, well outside anything the closed loop produces
plausibility:
  g1: [-1.0, 1.0]          # rad/s: IRU measurement range (space IRUs: 0.1-1 rad/s)
  g2: [-1.0, 1.0]          # rad/s
  g3: [-1.0, 1.0]          # rad/s
  phi_u: [-1.6, 1.6]       # rad: a sensor head cannot report beyond +-90 deg
  theta_u: [-1.6, 1.6]     # rad
  varpi1: [-700.0, 700.0]  # rad/s: ~6700 rpm, above any small wheel's speed limit
  varpi2: [-700.0, 700.0]  # rad/s
  varpi3: [-700.0, 700.0]  # rad/s
  ux: [-1.0, 1.0]          # N*m: 5x the 0.2 N*m wheel torque limit
  uy: [-1.0, 1.0]          # N*m
  uz: [-1.0, 1.0]          # N*m
monitors:                  # overrides of the calibrated monitor settings (docs/detection.md)
  g1: {rail: 0.02}         # rad/s: the packaged IRU's full scale (1.15 deg/s, fine-pointing class)
  g2: {rail: 0.02}
  g3: {rail: 0.02}
