# 2 ganged cabinets on 3 planks (the thesis ganged test, Ch. 2.2.3), elastomer-lined (damped) dishes of
# Table 3.1: rolling-resistance damping model (docs/damping.md). s, mu_r, load_exponent, c and the anisotropy
# (mu side to side / front to back, empirical) fitted jointly to the four damped pulse tests (n = 0.5) by ris_twin.study.calibration.fit_table_3_1 (tools/make_damped_figures.py).
name: ganged_damped
description: 2 ganged 720-kg cabinets, experimental eccentricity e = (0, 0.122) m, lined-dish bowl, rolling resistance + viscous damping
n_cabinets: 2
cabinet_mass: 720.0
cabinet_width: 0.70
cabinet_depth: 1.20
ecc_x: 0.0
ecc_y: 0.122
plank_spacing: 0.75
bearing_spacing: 1.00
bowl: {radius: 0.127, r_star: 0.0099943, slope: 0.07894, r_max: 0.09, lip_slope: 10000.0}
damping: {model: rolling, mu_r: 0.06715, load_exponent: 0.5473, load_ref: 1765.8, v_reg: 0.005, anisotropy: 1.183, c_exterior: 508.0, c_interior: 1016.0}
