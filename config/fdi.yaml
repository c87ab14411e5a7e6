# fdi_node parameters (ROS 2 params-file format):
#   ros2 run spacecraft_fdi fdi_node --ros-args --params-file config/fdi.yaml
# Every parameter, its unit and range: docs/ros.md (or `ros2 param describe /fdi_node NAME`).
# Keyed "/**" (any node name, any namespace): the file applies under -r __ns:=/sc1 too.
# An unknown (e.g. misspelled) parameter stops the node with exit code 2.
/**:
  ros__parameters:
    autostart: true            # configure + activate at start; false = wait for lifecycle calls
    model: ""                  # model file; "" = packaged config/models/deep_space_probe.yaml
    interface: ""              # interface file; "" = the one beside the model (docs/interface-format.md)
    selection: ""              # ARR selection; "" = the model's (packaged: config/selection.yaml)
    thresholds: ""             # thresholds; "" = the model's (packaged: config/thresholds.yaml)
    limits: ""                 # overrides of the interface's ranges and monitor settings; "" = none
    topics:                    # one per stream of the interface (these: the probe's)
      gyro: /gyro              # sensor_msgs/msg/Imu; a relative name resolves in the namespace
      uv_sensor: /uv_sensor    # geometry_msgs/msg/Vector3Stamped
      wheels: /wheels          # sensor_msgs/msg/JointState
      torque_cmd: /torque_cmd  # geometry_msgs/msg/Vector3Stamped
    qos_depth: 10              # input history depth (KEEP_LAST), messages
    qos_reliability: best_effort  # or reliable (then the publishers must be reliable)
    eval_rate_hz: 10.0         # residual evaluation rate, Hz
    max_staleness_s: 0.5       # older input (message time) -> STALE, s
    input_timeout_s: 0.5       # wall-clock input silence before the STALE check runs, s
    persistence_on: 3          # exceedances in a row that set FAULT
    persistence_off: 10        # in-bound ticks in a row that clear FAULT
    latch: false               # keep FAULT once set
    max_time_jump_s: 10.0      # stamp jump quarantined / new segment, s
    episode_reset_s: 3600.0    # an alarm episode ends after this long quiet, s
    max_diagnosis_cardinality: 2  # largest multiple-fault diagnosis
    late_confirm_s: 120.0      # unexplained sequential-only evidence joins after this long, s
    sequential_tests: true     # block CUSUM + long-horizon window tests (calibrated)
    monitors: true             # signal-level channel monitors (calibrated)
    estimates: true            # fault size/shape estimates
    adaptive_thresholds: true  # widen nonlinear residuals' thresholds by their filtering bound
    stale_check_period_s: 0.1  # wall-clock period of the input-silence check, s
    diagnostics_period_s: 1.0  # /diagnostics at least this often (and on change), s
    log_path: ""               # MCAP log of all inputs and outputs; "" = no log
    log_overwrite: false       # false: an existing log_path is kept, the log goes to STEM-<k>
    log_split_size_mb: 0.0     # split past this size, MiB (a rosbag2 bag directory); 0 = one file
    log_max_files: 0           # keep this many split files; 0 = all
    log_chunk_size_kb: 256     # MCAP chunk size: SIGKILL loses at most the chunk in progress
    log_flush_period_s: 2.0    # also end a chunk after this much wall time, s
    log_compression: zstd      # zstd, lz4 or none
    log_queue_size: 100000     # log writer-thread queue, messages; overflow dropped + counted
