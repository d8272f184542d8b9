# Single cabinet on a two-plank platform, bare steel dishes (thesis Ch. 5.3-5.4, calibrated).
name: single
description: one 720-kg cabinet, experimental eccentricity e = (0, 0.122) m, eq 5.4 bowl, eq 5.5 damping
n_cabinets: 1
cabinet_mass: 720.0
cabinet_width: 0.70
cabinet_depth: 1.20
ecc_x: 0.0
ecc_y: 0.122
plank_spacing: 0.75
bearing_spacing: 1.00
bowl: {radius: 0.127, r_star: 0.01201, slope: 0.095, r_max: 0.09, lip_slope: 10000.0}
damping: {model: calibrated}
