# diagnostic_aggregator (Jazzy) analyzers for spacecraft_fdi's /diagnostics:
#   ros2 run diagnostic_aggregator aggregator_node --ros-args --params-file config/diagnostic_aggregator.yaml
#   ros2 launch spacecraft_fdi fdi_demo.launch.py aggregator:=true      (does the same)
# Output on /diagnostics_agg (rqt_robot_monitor, Foxglove's Diagnostics panels), the worst level
# on /diagnostics_toplevel_state.
#
# fdi_node names its statuses "<node>: <path>" (diagnostic_updater's convention; <node> = the
# fully qualified node name without the leading "/": "fdi_node", "sc1/fdi_node"), <path> one of
# components/<c>, residuals/<id>, streams/<s>, isolation, node. The aggregator turns every "/"
# inside a status name into " ", so the hierarchy comes from the analyzer paths below:
#   /FDI/Components/gyro1 ... /FDI/Residuals/ARR1 ... /FDI/Streams/gyro ... /FDI/Node/isolation
# Matching is by `contains` on ": <group>/", so a node under any name or namespace lands in the
# right group; `remove_prefix` strips the default node's prefix ("fdi_node: components/"), and a
# renamed or namespaced node keeps its prefix in the item name ("sc1 fdi_node: components
# gyro1"), so two instances never merge. For one fixed deployment, add e.g.
# `expected: ["fdi_node: node"]` to the node analyzer: a node that stops publishing then shows
# as an error ("Missing") instead of going stale.
#
# Keyed "/**": the aggregator's node is named "analyzers" by diagnostic_aggregator; the wildcard
# also applies under a namespace or a renamed node. Checked by test/ros/test_ros_launch_file.py.
/**:
  ros__parameters:
    pub_rate: 1.0            # Hz, /diagnostics_agg rate
    path: ""                 # base path (none: "/FDI/..." at the top)
    fdi:
      type: diagnostic_aggregator/AnalyzerGroup
      path: FDI
      analyzers:
        components:
          type: diagnostic_aggregator/GenericAnalyzer
          path: Components   # gyro1..gyro3, uv_x, uv_y, wheel1..wheel3: OK/WARN suspect/ERROR fault
          contains: [": components/"]
          remove_prefix: ["fdi_node: components/"]
          timeout: 5.0       # s without an update -> STALE (the node sends at least every 1 s)
        residuals:
          type: diagnostic_aggregator/GenericAnalyzer
          path: Residuals    # one per evaluated ARR: value, threshold, signature
          contains: [": residuals/"]
          remove_prefix: ["fdi_node: residuals/"]
          timeout: 5.0
        streams:
          type: diagnostic_aggregator/GenericAnalyzer
          path: Streams      # gyro, uv_sensor, wheels, torque_cmd: OK/WARN invalid/STALE
          contains: [": streams/"]
          remove_prefix: ["fdi_node: streams/"]
          timeout: 5.0
        node:
          type: diagnostic_aggregator/GenericAnalyzer
          path: Node         # the isolation verdict and the live node's counters
          regex: ['^.+: (isolation|node)$']
          remove_prefix: ["fdi_node: "]
          timeout: 5.0
