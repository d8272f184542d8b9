# table_source parameters (ros2 run ris_twin table_source --ros-args --params-file this.yaml).
# Meaning and ranges: docs/nodes.md and `ros2 param describe /table_source <name>`.
table_source:
  ros__parameters:
    bag: ""    # MCAP bag to replay; empty = simulate the motion below
    rate: 1.0    # replay/simulation speed: 1 = real time, 2 = twice as fast, 0 = as fast as the subscribers keep up  [0, 1000]
    loop: false    # replay: start again at the end (no end marker then)
    start_offset_s: 0.0    # replay: skip this much bag time from the start (s)  [0, 1e+06]
    # topics: ["table_motion"]    # replay: contract keys or names to publish; empty = all input topics present (an empty list cannot be written in a params file: leave it out)
    publish_clock: false    # publish /clock from the sample time (bag time on replay)
    paused: false    # pause/resume publishing at runtime
    motion: "pulse"    # simulate: pulse, pulse:disp=..,vel=.., verteq2 or file:PATH
    scale_percent: 100.0    # simulate: motion scale (%)  [0, 1000]
    duration_s: 0.0    # simulate: duration (s); 0 = the motion's  [0, 100000]
    lvdt_noise_m: 0.0    # simulate: LVDT noise std (m)  [0, 1]
    string_pot_noise_m: 0.0    # simulate: string-pot noise std (m)  [0, 1]
    accel_noise: 0.0    # simulate: accelerometer noise std (m/s^2)  [0, 100]
    noise_seed: 0    # simulate: noise seed  [0, 2.14748e+09]
    block_ms: 15.625    # samples per published block, as a duration (ms); 15.625 ms = 64 samples at 4096 Hz  [0.01, 10000]
    wait_for_subscribers: 1    # wait for this many subscribers of the table motion before the first sample  [0, 100]
    wait_timeout_s: 30.0    # give up waiting for subscribers after this long (s); 0 = forever  [0, 1e+06]
    max_blocks_ahead: 16    # rate 0: at most this many blocks ahead of the twin's output  [1, 150]
    run_id: ""    # the run's id, announced on /ris/test_info and carried by every block; empty = a new one
    wait_for_twin: false    # wait for the twin's /ris/twin/ready of this run before the first sample (at most wait_timeout_s)
    twin_timeout_s: 10.0    # rate 0: no twin output for this long (s, wall) = twin lost: go on unpaced, one log line; a restarted twin is picked up again  [0.1, 600]
    preset: "single"    # platform preset name (msg_config/presets) or path to a preset YAML
    cabinets: 0    # number of ganged cabinets N; 0 = the preset's  [0, 16]
    ecc_x: .nan    # mass eccentricity e_x (m); NaN = the preset's
    ecc_y: .nan    # mass eccentricity e_y (m); NaN = the preset's
    direction: "side-to-side"    # loading direction: front-to-back, side-to-side or degrees
    sample_rate_hz: 4096.0    # input sample rate (Hz) = 1 / integration step  [20, 100000]
