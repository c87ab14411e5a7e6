# fdi_node parameters (ROS 2 params-file format):
#   ros2 run spacecraft_fdi fdi_node --ros-args --params-file config/fdi.yaml
# Every parameter, its unit, range and when it can be set: docs/ros.md (or `ros2 param describe
# /fdi_node NAME`). Keyed "/**" (any node name, any namespace): the file applies under
# -r __ns:=/sc1 too. An unknown (e.g. misspelled) parameter stops the node with exit code 2.
# GENERATED from the declarations (contract.FdiConfig, ros/params.py):
#   python -m spacecraft_fdi.ros.params --write
/**:
  ros__parameters:
    autostart: true  # configure and activate the managed (lifecycle) node at start; false = stay unconfigured until a lifecycle manager (or `ros2 lifecycle set`) drives the transitions
    model: ''  # model file (YAML); empty = the packaged model
    interface: ''  # interface file (streams, topics, message fields, components); empty = interfaces/NAME.yaml beside the model's models/NAME.yaml
    selection: ''  # ARR selection file; empty = the model's default (packaged model: config/selection.yaml)
    thresholds: ''  # residual thresholds file; empty = the model's default (packaged model: config/thresholds.yaml)
    limits: ''  # limits file overriding the interface's plausibility ranges and monitor settings; empty = none
    qos_depth: 10  # input subscription history depth (KEEP_LAST; reliable inputs use at least 5000, ros/qos.py), messages
    qos_reliability: best_effort  # input subscriptions' reliability: best_effort (sensor-data QoS) or reliable (matches reliable publishers only)
    eval_rate_hz: 10.0  # evaluation clock rate of the residuals, Hz
    max_staleness_s: 0.5  # a stream older than this (message time) is STALE, s
    persistence_on: 3  # consecutive exceedances that set FAULT, ticks
    persistence_off: 10  # consecutive in-bound ticks that clear FAULT, ticks
    latch: false  # keep FAULT once set (until restart)
    isolation_settle_s: 10.0  # time a fired pattern must stay unchanged before quiet residuals exonerate faults, s
    sequential_tests: true  # run the calibrated block CUSUM and long-horizon window tests
    episode_reset_s: 3600.0  # an alarm episode ends after this long with nothing firing (message time), s
    max_time_jump_s: 10.0  # a sample this far ahead of/behind the other streams' clock is quarantined; a jump most streams share starts a new segment (must exceed max_staleness_s), s
    monitors: true  # run the calibrated signal-level channel monitors
    max_diagnosis_cardinality: 2  # largest multiple-fault diagnosis, faults
    estimates: true  # estimate the size and shape of the diagnosed faults
    adaptive_thresholds: true  # widen nonlinear residuals' thresholds by their filtering bound
    native: auto  # native kernels (spacecraft_fdi/native): auto (C where built), native (C or refuse), python (the Python twins)
    late_confirm_s: 120.0  # sequential-only evidence the best diagnosis does not explain joins an open episode after persisting this long, s
    input_timeout_s: 0.5  # wall-clock input silence before the STALE check runs, s (guards fast simulations against CPU hiccups)
    stale_check_period_s: 0.1  # wall-clock period of the input-silence check, s
    diagnostics_period_s: 1.0  # /diagnostics at least this often (message time), and on every level change, s
    log_path: ''  # MCAP log of every input and output; empty = no log
    log_overwrite: false  # overwrite an existing log_path; false = log to the first free STEM-<k>.mcap instead (said in the node's log)
    log_split_size_mb: 0.0  # split the log past this size (a rosbag2 bag directory); 0 = one MCAP file, MiB
    log_max_files: 0  # keep at most this many split files (oldest deleted); 0 = keep all
    log_chunk_size_kb: 256  # MCAP chunk size: after SIGKILL the log is recoverable up to the last complete chunk, KiB
    log_flush_period_s: 2.0  # also end an MCAP chunk after this much wall time, s
    log_compression: zstd  # MCAP chunk compression: zstd, lz4 or none
    log_queue_size: 100000  # messages queued for the log's writer thread; beyond that a message is dropped and counted (log_dropped)
    topics:  # one per stream of the interface (these: the probe's)
      gyro: /gyro  # input topic, sensor_msgs/msg/Imu (g1, g2, g3: rad/s)
      uv_sensor: /uv_sensor  # input topic, geometry_msgs/msg/Vector3Stamped (phi_u, theta_u: rad)
      wheels: /wheels  # input topic, sensor_msgs/msg/JointState (varpi1, varpi2, varpi3: rad/s)
      torque_cmd: /torque_cmd  # input topic, geometry_msgs/msg/Vector3Stamped (ux, uy, uz: N*m)
