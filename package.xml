<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>spacecraft_fdi</name>
  <version>0.1.0</version>
  <description>
    Onboard fault detection and isolation (FDI) for a deep-space spacecraft: structural and
    graph-based diagnosability analysis, exact ARR selection, model-generated residuals, an rclpy
    FDI node, a companion attitude simulator, MCAP logging and offline replay.
  </description>
  <maintainer email="maintainers@spacecraft-fdi.invalid">spacecraft_fdi maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every key is checked against ros/rosdistro: test/data/rosdep_keys.yaml names the file and
       commit (test/project/test_rosdep_keys.py). mcap-ros2-support and python3-rosbags-pip are pip keys
       (README, "Building and running on a ROS 2 Jazzy install"). -->
  <build_depend>python3-dev</build_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>ros2cli</exec_depend>
  <exec_depend>diagnostic_aggregator</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-sympy</exec_depend>
  <exec_depend>python3-networkx</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>mcap-ros2-support</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-catkin-pkg-modules</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>
  <test_depend>python3-jsonschema</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
