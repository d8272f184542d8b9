# udp_source parameters (ros2 run ris_twin udp_source --ros-args --params-file this.yaml).
# Meaning and ranges: docs/daq.md and `ros2 param describe /udp_source <name>`.
udp_source:
  ros__parameters:
    map: ""    # channel map YAML (msg_config/daq/*.yaml); empty = the thesis' 11 channels (msg_config/daq/thesis_11ch.yaml)
    bind: "127.0.0.1"    # address the UDP socket binds to; any other than 127.0.0.1 (e.g. the lab NIC's, or 0.0.0.0) must be given explicitly
    port: 25000    # UDP port the DAQ sends to; 0 = a free port (logged, in test_info)  [0, 65535]
    block_size: 64    # samples per published block  [1, 65536]
    samples_per_datagram: 0    # samples k every datagram must hold; 0 = any whole number of frames  [0, 8192]
    reorder_window: 4    # datagrams held after a missing one before its samples count as lost (reordered datagrams within it are put back in order)  [0, 1024]
    reorder_timeout_s: 0.02    # a missing datagram is given up after this long (s, wall) even when no more datagrams arrive  [0, 10]
    restart_back_s: 0.5    # a counter this far (s of samples) behind = the Simulink model restarted: the run segment ends  [0.01, 3600]
    refuse_after: 16    # this many malformed datagrams before any good one = the map does not fit the stream: refused with the field named, exit 1  [1, 1e+06]
    silence_s: 1.0    # no datagram for this long (s, wall) after streaming started raises the daq alarm  [0.01, 3600]
    idle_end_s: 0.0    # no datagram for this long (s, wall) after streaming started ends the run (end marker, status finished, exit 0); 0 = run until stopped  [0, 1e+06]
    wait_for_subscribers: 1    # hold the first blocks until the table motion has this many subscribers (DDS matches a new publisher late: what is published before is lost)  [0, 100]
    wait_timeout_s: 3.0    # hold them at most this long (s, wall), then publish and say so  [0, 60]
    wait_for_twin: false    # hold them also until the twin of this run says its table-motion subscription matched this source (/ris/twin/ready inputs >= 1: the reader's side of the match)
    motion: "daq"    # what the lab runs, for /ris/test_info (a label)
    scale_percent: 100.0    # the motion's scale, for /ris/test_info (%)  [0, 1000]
    run_id: ""    # the run's id, announced on /ris/test_info and carried by every block; empty = a new one
    preset: "single"    # platform preset name (msg_config/presets) or path to a preset YAML
    cabinets: 0    # number of ganged cabinets N; 0 = the preset's  [0, 16]
    ecc_x: .nan    # mass eccentricity e_x (m); NaN = the preset's
    ecc_y: .nan    # mass eccentricity e_y (m); NaN = the preset's
    direction: "side-to-side"    # loading direction: front-to-back, side-to-side or degrees
