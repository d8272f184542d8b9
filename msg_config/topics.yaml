# ris_twin topic contract: every node, the recorder, the replay and the docs read this file.
# Types are standard common_interfaces types only. Rates in Hz. QoS: reliability, durability, depth.
# Sample blocks: std_msgs/Float64MultiArray with layout.dim[0] = (label "sample", size k) and
# layout.dim[1] = (label = the comma-separated column names, size c); data is row-major k x c.
# Column "t" is each sample's acquisition time in seconds (same clock as the header-less block's
# publish; on replay, bag time). Every sample's time is kept.
version: 1
frames:
  world: world
  table: table
  platform: platform
  platform_measured: platform_measured
qos_profiles:
  stream: {reliability: reliable, durability: volatile, depth: 1000}
  latched: {reliability: reliable, durability: transient_local, depth: 1}
  state: {reliability: reliable, durability: volatile, depth: 50}
  # the twin's output: a reader that matches the writer late (a restarted twin matches each reader on the
  # reader's own schedule, up to 3 s late) is sent the writer's history, in order (1000 blocks = 15.6 s at
  # 4096 Hz and 64 samples a block); a VOLATILE reader lost those rows
  history: {reliability: reliable, durability: transient_local, depth: 1000}
topics:
  table_motion:
    name: /ris/table/motion
    type: std_msgs/msg/Float64MultiArray
    qos: stream
    rate_hz: 4096
    block: true
    columns: [t, d_x, d_y, a_x, a_y]
    units: [s, m, m, m/s^2, m/s^2]
    frame: table
    description: LVDT table displacement and table acceleration in the table axes (X_t, Y_t), batched.
  string_pots:
    name: /ris/sensors/string_pots
    type: std_msgs/msg/Float64MultiArray
    qos: stream
    rate_hz: 4096
    block: true
    columns: [t, dl_1, dl_2, dl_3]
    units: [s, m, m, m]
    frame: world
    description: Change in length of string pots 1 (longitudinal), 2 and 3 (transverse), thesis Ch. 2.2.5.
  platform_accel:
    name: /ris/sensors/platform_accel
    type: std_msgs/msg/Float64MultiArray
    qos: stream
    rate_hz: 4096
    block: true
    columns: [t, a1_long, a1_trans, a2_long, a2_trans]
    units: [s, m/s^2, m/s^2, m/s^2, m/s^2]
    frame: platform
    description: The two platform accelerometers' longitudinal/transverse channels (total acceleration).
  test_info:
    name: /ris/test_info
    type: std_msgs/msg/String
    qos: latched
    rate_hz: 0
    description: JSON of the test (platform parameters, motion, direction, sensor layout); latched.
  clock:
    name: /clock
    type: rosgraph_msgs/msg/Clock
    qos: {reliability: best_effort, durability: volatile, depth: 10}
    rate_hz: 100
    description: Bag time on replay (use_sim_time).
  twin_block:
    name: /ris/twin/block
    type: std_msgs/msg/Float64MultiArray
    qos: history
    rate_hz: 4096
    block: true
    columns: dynamic   # t, the 6+2n states (eq 5.2 names), ddu_x, ddu_y, ddtheta, a_1x, a_1y, ... a_Nx, a_Ny
    frame: table
    description: Every integrated sample, with the input sample's stamp (the equivalence contract).
  forecast:
    name: /ris/twin/forecast
    type: std_msgs/msg/Float64MultiArray
    qos: state
    rate_hz: 20
    block: true
    columns: dynamic   # t, u_x, u_y, theta, r_1x, r_1y, ..., r_nx, r_ny, lip_offset
    frame: table
    description: The impact forecast's trajectory (twin with --forecast), 50 Hz over the horizon from the stamp of row 0, ending at the first sample within the margin of a lip; its figures (time to impact, bearing, bowl, band) are the impact_forecast status on /ris/twin/alarms. An empty block = no forecast.
  estimate:
    name: /ris/twin/estimate
    type: sensor_msgs/msg/JointState
    qos: state
    rate_hz: 50
    frame: table
    description: The estimated state (twin with --forecast, from the estimated state) - the model corrected by the string pots (docs/observer.md), beside the open-loop /ris/twin/state; same names and layout.
  estimate_residual:
    name: /ris/twin/estimate_residual
    type: sensor_msgs/msg/JointState
    qos: state
    rate_hz: 50
    frame: table
    description: Measured minus estimated platform pose (u_x, u_y, theta; m, rad) at the latest sample, and the observer's rms innovation over the last second (u_x_rms, u_y_rms, theta_rms).
  twin_state:
    name: /ris/twin/state
    type: sensor_msgs/msg/JointState
    qos: state
    rate_hz: 50
    frame: table
    description: Latest model state by name (u_x, u_y, theta, r_1x ... ; velocity = rates); for plot tools.
  platform_pose:
    name: /ris/twin/pose
    type: geometry_msgs/msg/PoseStamped
    qos: state
    rate_hz: 50
    frame: table
    child_frame: platform
    description: Twin platform pose, table -> platform.
  balls:
    name: /ris/twin/balls
    type: geometry_msgs/msg/PoseArray
    qos: state
    rate_hz: 50
    frame: table
    description: Ball centres (xi_i + r_i) in the table frame.
  cabinet_accel:
    name: /ris/twin/cabinet_accel
    type: sensor_msgs/msg/JointState
    qos: state
    rate_hz: 50
    frame: table
    description: Cabinet total accelerations (eq 5.6, at each cabinet's centroid) a_jx, a_jy and |a_j| in g as named values.
  measured_pose:
    name: /ris/measured/pose
    type: geometry_msgs/msg/PoseStamped
    qos: state
    rate_hz: 50
    frame: table
    child_frame: platform_measured
    description: Platform pose from the string pots (exact inverse of the string geometry).
  residual:
    name: /ris/twin/residual
    type: sensor_msgs/msg/JointState
    qos: state
    rate_hz: 50
    frame: table
    description: Measured minus predicted (u_long, u_trans, theta, a_long, a_trans).
  alarms:
    name: /ris/twin/alarms
    type: diagnostic_msgs/msg/DiagnosticArray
    qos: {reliability: reliable, durability: transient_local, depth: 20}
    rate_hz: 50
    description: One DiagnosticStatus per alarm kind (impact_predicted, displacement_margin, acceleration, measured_impact, health; impact_forecast with --forecast).
  twin_ready:
    name: /ris/twin/ready
    type: std_msgs/msg/String
    qos: latched
    rate_hz: 0
    description: JSON readiness of the twin (run_id, instance, resume_t, node/host/pid); latched. The source and ris-twin live wait for it.
  run_status:
    name: /ris/run_status
    type: std_msgs/msg/String
    qos: latched
    rate_hz: 0
    description: JSON end-of-run marker (run_id, status completed|interrupted|failed, reason, t_last); latched, in every bag.
  markers:
    name: /ris/twin/markers
    type: visualization_msgs/msg/MarkerArray
    qos: {reliability: reliable, durability: volatile, depth: 10}
    rate_hz: 30
    frame: table
    description: The scene for RViz2 / Foxglove 3D (viewer node, display rate) - deck, bowls (CYLINDER, diameter 2 r_max = the lip), top frame, cabinets (CUBE), balls (SPHERE_LIST); stamp = the twin sample shown.
