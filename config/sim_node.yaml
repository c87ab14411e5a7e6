# sim_node parameters (ROS 2 params-file format), used by launch/fdi_demo.launch.py:
#   ros2 run spacecraft_fdi sim_node --ros-args --params-file config/sim_node.yaml
sim_node:
  ros__parameters:
    scenario: case3            # packaged name (nominal, case1..case5) or a scenario YAML file
    seed: -1                   # -1 = the scenario's seed
    real_time_factor: 1.0      # simulated s per wall s (> 1 also publishes /clock)
    duration: 0.0              # simulated s; 0 = the scenario's
    config: ""                 # simulator configuration; "" = packaged config/sim.yaml
    publish_truth: true        # ground truth on /truth/*
    wait_for_subscribers: 1    # start once this many subscriptions match /gyro (0 = at once)
    wait_timeout: 30.0         # s to wait for them before exiting with code 1
    qos_reliability: best_effort
    qos_depth: 5
