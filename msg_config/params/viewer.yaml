# viewer parameters (ros2 run ris_twin viewer --ros-args --params-file this.yaml).
# Meaning and ranges: docs/viz.md and `ros2 param describe /viewer <name>`.
viewer:
  ros__parameters:
    view: ""    # Rerun live view: '' none, spawn (native viewer), web (web viewer on 127.0.0.1) or a viewer URL rerun+http://HOST:PORT/proxy
    save: ""    # also save the live Rerun stream to this .rrd file; '' = no file
    display_rate_hz: 30.0    # 3D frames and markers per second (wall time)  [1, 240]
    series_rate_hz: 200.0    # plots decimated (peak-preserving) to this rate; 0 = every sample  [0, 100000]
    trail_s: 0.5    # ball trails (s)  [0, 60]
    markers: true    # publish the scene as a MarkerArray on /ris/twin/markers
    run_id: ""    # show only this run; empty = the first run announced on /ris/test_info
