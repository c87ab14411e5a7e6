# Every rosdep key package.xml may name, each checked by hand against the ros/rosdistro file and
# commit named in `sources` (read 2026-12-23, the newest ros/rosdistro commit reachable here,
# 8468e88 of 2026-08-22; was 000730d / 0006cda of 2023). test/project/test_rosdep_keys.py checks that package.xml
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
    commit: 8468e88ccd523427f9131e39d2af0938f1c298b2
  jazzy:
    repo: ros/rosdistro
    file: jazzy/distribution.yaml
    commit: 8468e88ccd523427f9131e39d2af0938f1c298b2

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
  # pip keys (`ubuntu: pip: packages: [...]`: rosdep installs them with pip). mcap-ros2-support
  # is the only key that brings the `mcap` Python package (its dependency, with lz4 and
  # zstandard); the tests also decode our bags with its `mcap_ros2` decoder.
  mcap-ros2-support: {source: python, depend: exec, pip: mcap-ros2-support,
                      imports: [mcap, mcap_ros2, lz4, zstandard]}
  python3-rosbags-pip: {source: python, depend: test, pip: rosbags, imports: [rosbags]}
  # the result schemas (config/schemas/) checked by an independent validator in the tests
  python3-jsonschema: {source: python, depend: test, imports: [jsonschema]}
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
  # fdi_node's fdi/reset service (std_srvs/srv/Trigger)
  std_srvs: {source: jazzy, repository: common_interfaces, depend: exec, imports: [std_srvs]}
  ament_index_python: {source: jazzy, repository: ament_index, depend: exec,
                       imports: [ament_index_python]}
  launch: {source: jazzy, repository: launch, depend: exec, imports: [launch]}
  launch_ros: {source: jazzy, repository: launch_ros, depend: exec, imports: [launch_ros]}
  # `ros2 launch` itself (the CLI verb), for launch/fdi_demo.launch.py
  ros2launch: {source: jazzy, repository: launch_ros, depend: exec, imports: []}
  # `ros2 fdi ...` (spacecraft_fdi/cli/ros2verb.py, a ros2cli.command entry point)
  ros2cli: {source: jazzy, repository: ros2cli, depend: exec, imports: [ros2cli]}
  # aggregator_node, started by fdi_demo.launch.py with aggregator:=true
  diagnostic_aggregator: {source: jazzy, repository: diagnostics, depend: exec, imports: []}

# Imported by the package but without a rosdep key at the commits above: none since the
# re-check of 2026-12-23 (`mcap` comes with the mcap-ros2-support key).
pip_only: {}

# Imported only by tests that need the venv's test extras (setup.py TEST); marked
# `@pytest.mark.venv` and skipped with the reason when not installed (colcon test on a ROS
# install).
venv_only:
  # a dask.distributed dependency: the campaign tests send their test module by value
  cloudpickle: {pip: cloudpickle, reason: "comes with the campaign extra (dask); no rosdep key"}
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
  dask: {extra: campaign, pip: dask,
         reason: "the campaign cluster's configuration (no automatic re-runs); no rosdep key"}
