# twin parameters (ros2 run ris_twin twin --ros-args --params-file this.yaml).
# Meaning and ranges: docs/nodes.md and `ros2 param describe /twin <name>`.
twin:
  ros__parameters:
    preset: "single"    # platform preset name (msg_config/presets) or path to a preset YAML
    cabinets: 0    # number of ganged cabinets N; 0 = the preset's  [0, 16]
    ecc_x: .nan    # mass eccentricity e_x (m); NaN = the preset's
    ecc_y: .nan    # mass eccentricity e_y (m); NaN = the preset's
    direction: "side-to-side"    # loading direction: front-to-back, side-to-side or degrees
    sample_rate_hz: 4096.0    # input sample rate (Hz) = 1 / integration step  [20, 100000]
    from_test_info: true    # take platform and direction from /ris/test_info when it arrives before the first sample
    keep_platform: false    # with from_test_info: keep this node's platform (direction and rate from test_info): twin a replay with another model than it was recorded with
    output_rate_hz: 50.0    # rate of state/pose/balls/cabinet/residual/alarm topics (Hz)  [1, 1000]
    dead_input_s: 1.0    # no input for this long (s, wall time) raises the health alarm  [0.05, 3600]
    margin_fraction: 0.8    # displacement-margin warning at this fraction of the capacity  [0.01, 1]
    capacity_m: 0.18    # displacement capacity d_max (m), 2 r_max  [0.001, 10]
    accel_levels_g: [0.25, 0.3, 0.33]    # cabinet acceleration levels (g): operational, allowable, impact
    accel_point: "centroid"    # where the acceleration alarm evaluates eq 5.6 on each cabinet: centroid (the thesis' a_max) or mass_centre (centroid + e); the block's a_jx, a_jy stay at the centroid
    hysteresis: 0.05    # relative hysteresis for clearing an alarm  [0, 0.99]
    clear_after_s: 0.5    # an alarm clears after staying below for this long (s)  [0, 3600]
    measured_spike_g: 0.6    # measured platform acceleration spike = impact (g)  [0.01, 1000]
    run_id: ""    # serve only this run (the run_id of /ris/test_info); empty = the run announced there
    checkpoint_dir: ""    # folder of the state checkpoints a restarted twin resumes from; empty = $XDG_STATE_HOME/ris_twin/checkpoints, 'none' = no checkpoints
    start_timeout_s: 5.0    # no sample this long after the run was announced raises 'no input since start' (s, wall time)  [0.1, 3600]
    info_wait_s: 2.0    # blocks of a run wait this long for its /ris/test_info (s, wall time)  [0, 60]
    wait_for_subscribers: 0    # hold the input until /ris/twin/block has this many subscribers (the recorder: a restarted twin's publisher matches late)  [0, 100]
    subscriber_wait_s: 5.0    # hold the input for at most this long for those subscribers (s)  [0, 60]
    forecast: false    # impact forecast: integrate the rest of the drive ahead from the estimated state (/ris/twin/forecast, alarm impact_forecast)
    forecast_rate_hz: 20.0    # forecasts per second of sample stamps (Hz)  [0.1, 200]
    forecast_horizon_s: 3.0    # how far each forecast looks ahead (s)  [0.1, 30]
    forecast_margin_m: 0.005    # warn when a forecast ball comes within this of the lip (m)  [0, 0.5]
    forecast_band_gain: 0.1    # the forecast band: the drive's gain x (1 -+ this); 0 = no band  [0, 0.5]
    forecast_source: "estimated"    # the forecast's start: estimated (the observer: model + string pots) or open_loop (the twin's own state)
    drive: ""    # the table's command (a motion spec: file:PATH, verteq2, pulse...); empty = the run's test_info motion_spec
    drive_scale_percent: .nan    # the drive's scale (%); NaN = the run's
    drive_direction: ""    # the drive's direction (a name or degrees); empty = the run's
    drive_offset_s: 0.0    # the stamp at which the drive's t = 0 plays (s)  [-1e+06, 1e+06]
