# nav2_lifecycle_manager driving fdi_node (docs/ros.md, "Lifecycle managers and bonds").
# fdi_node offers the lifecycle services nav2's manager calls (change_state, get_state) but no
# bond (the bond protocol needs bondcpp/bondpy and bond_msgs, which are not on the registries
# this project builds from): bond_timeout 0.0 tells the manager not to wait for one. With the
# default 4.0 it aborts bring-up ("Server fdi_node was unable to be reached after 4.00s by bond").
# Start fdi_node with autostart:=false so that the manager is the only one driving it:
#   ros2 run spacecraft_fdi fdi_node --ros-args -p autostart:=false
#   ros2 run nav2_lifecycle_manager lifecycle_manager --ros-args \
#       -r __node:=lifecycle_manager_fdi --params-file config/nav2_lifecycle_manager.yaml
lifecycle_manager_fdi:
  ros__parameters:
    node_names: [fdi_node]
    autostart: true
    bond_timeout: 0.0          # s; 0 = no bond (required for fdi_node)
    attempt_respawn_reconnection: false
