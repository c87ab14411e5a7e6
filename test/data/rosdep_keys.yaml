# Every rosdep key package.xml may name, each checked by hand against the ros/rosdistro file and
# commit named in `sources` (read 2026-12-15). test/test_rosdep_keys.py checks that package.xml
# uses only these keys, in the dependency kind given here, and that every third-party or ROS
# package the sources, the launch file and the tests import is either declared through one of
# these keys or listed under `pip_only` / `venv_only` with the reason.
#
# To add a dependency: find its key in the rosdistro file (python3-* keys: rosdep/python.yaml or
# rosdep/base.yaml; ROS packages: the `packages:` list of a repository in jazzy/distribution.yaml,
# or the repository name itself when it releases a single package), add it below with the file
# and commit you read, then add it to package.xml.

sources:
  python:
    repo: ros/rosdistro
    file: rosdep/python.yaml
    commit: 000730dc5f916eb05b15d3f183bd1c17bf1b4722
  jazzy:
    repo: ros/rosdistro
    file: jazzy/distribution.yaml
    commit: 0006cdad667d515a8328dae16964acbaf8fe1ad7

# key -> source it was found in, where in that file (`repository` for distribution.yaml), the
# dependency kind package.xml declares it as, and the Python import names it provides.
keys:
  # --- rosdep/python.yaml (each has an `ubuntu:` entry resolving to the apt package of the
  # same name on Noble) ---
  python3-numpy: {source: python, depend: exec, imports: [numpy]}
  # Python headers for the optional C extension of the MSO search (without them the pure-Python
  # search runs); `python3-dev: ubuntu: [python3-dev]` in rosdep/python.yaml.
  python3-dev: {source: python, depend: build, imports: []}
  python3-scipy: {source: python, depend: exec, imports: [scipy]}
  python3-sympy: {source: python, depend: exec, imports: [sympy]}
  python3-networkx: {source: python, depend: exec, imports: [networkx]}
  python3-matplotlib: {source: python, depend: exec, imports: [matplotlib]}
  python3-yaml: {source: python, depend: exec, imports: [yaml]}
  python3-pytest: {source: python, depend: test, imports: [pytest]}
  # package.xml parser of colcon-ros and rosdep (test_rosdep_keys.py validates with it)
  python3-catkin-pkg-modules: {source: python, depend: test, imports: [catkin_pkg]}
  # --- jazzy/distribution.yaml (released ROS 2 Jazzy packages) ---
  rclpy: {source: jazzy, repository: rclpy, depend: exec, imports: [rclpy]}
  rcl_interfaces: {source: jazzy, repository: rcl_interfaces, depend: exec,
                   imports: [rcl_interfaces]}
  builtin_interfaces: {source: jazzy, repository: rcl_interfaces, depend: exec,
                       imports: [builtin_interfaces]}
  lifecycle_msgs: {source: jazzy, repository: rcl_interfaces, depend: exec,
                   imports: [lifecycle_msgs]}
  rosgraph_msgs: {source: jazzy, repository: rcl_interfaces, depend: exec,
                  imports: [rosgraph_msgs]}
  std_msgs: {source: jazzy, repository: common_interfaces, depend: exec, imports: [std_msgs]}
  sensor_msgs: {source: jazzy, repository: common_interfaces, depend: exec,
                imports: [sensor_msgs]}
  geometry_msgs: {source: jazzy, repository: common_interfaces, depend: exec,
                  imports: [geometry_msgs]}
  diagnostic_msgs: {source: jazzy, repository: common_interfaces, depend: exec,
                    imports: [diagnostic_msgs]}
  ament_index_python: {source: jazzy, repository: ament_index, depend: exec,
                       imports: [ament_index_python]}
  launch: {source: jazzy, repository: launch, depend: exec, imports: [launch]}
  launch_ros: {source: jazzy, repository: launch_ros, depend: exec, imports: [launch_ros]}
  # `ros2 launch` itself (the CLI verb), for launch/fdi_demo.launch.py
  ros2launch: {source: jazzy, repository: launch_ros, depend: exec, imports: []}
  # aggregator_node, started by fdi_demo.launch.py with aggregator:=true
  diagnostic_aggregator: {source: jazzy, repository: diagnostics, depend: exec, imports: []}

# Imported by the package but without a rosdep key at the commits above: a user installs them
# with pip (README, "Building and running on a ROS 2 Jazzy install"). rosbag2's `mcap_vendor`
# and `rosbag2_storage_mcap` are the C++ MCAP library and storage plugin: no Python module.
pip_only:
  mcap: {pip: mcap, reason: "no python3-mcap key in rosdep/python.yaml; mcap_vendor is C++ only"}
  zstandard: {pip: zstandard, via: mcap, reason: "an mcap dependency (zstd chunks); no rosdep key"}
  lz4: {pip: lz4, via: mcap, reason: "an mcap dependency (lz4 chunks); no rosdep key"}

# Imported only by tests that need the venv's test extras (setup.py TEST); marked
# `@pytest.mark.venv` and skipped with the reason when not installed (colcon test on a ROS
# install).
venv_only:
  rosbags: {pip: rosbags, reason: "no rosdep key; independent rosbag2 reader the tests check logs with"}
  faultdiagnosistoolbox: {pip: faultdiagnosistoolbox, reason: "no rosdep key; reference structural analysis"}

# Imported lazily (inside functions) by an optional feature behind a setup.py extra: not
# exec_depend; the package imports and runs without them, and the feature says which extra to
# install. `key` names the rosdep key where one exists (checked in the source named), should the
# feature become core.
optional:
  tqdm: {extra: campaign, pip: tqdm, key: python3-tqdm, source: python,
         reason: "campaign progress bar"}
  pyarrow: {extra: campaign, pip: pyarrow, reason: "campaign runs.parquet; no rosdep key"}
  distributed: {extra: campaign, pip: distributed,
                reason: "campaign workers (dask.distributed); no rosdep key"}
