# sim_node parameters (ROS 2 params-file format), used by launch/fdi_demo.launch.py:
#   ros2 run spacecraft_fdi sim_node --ros-args --params-file config/sim_node.yaml
# Keyed "/**" (any node name, any namespace); an unknown parameter stops sim_node (exit 2).
/**:
  ros__parameters:
    scenario: case3            # packaged name (nominal, case1..case5) or a scenario YAML file
    seed: -1                   # -1 = the scenario's seed
    real_time_factor: 1.0      # simulated s per wall s (/clock is always published)
    duration: 0.0              # simulated s; 0 = the scenario's
    config: ""                 # simulator configuration; "" = packaged config/sim.yaml
    publish_truth: true        # ground truth on /truth/*
    wait_for_subscribers: 1    # start once every sensor topic has this many (0 = at once)
    wait_timeout: 30.0         # s to wait for them before exiting with code 1
    qos_reliability: best_effort  # sensor topics; or reliable
    qos_depth: 5               # sensor topics' keep-last depth (5000 at least when reliable)
    recovery: false            # apply the recovery actions of fdi/actions (docs/recovery.md)
