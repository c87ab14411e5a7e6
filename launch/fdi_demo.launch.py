# SPDX-License-Identifier: Apache-2.0
"""Launch sim_node and fdi_node with the packaged params files (a ROS 2 Jazzy install).

    ros2 launch spacecraft_fdi fdi_demo.launch.py scenario:=case3 real_time_factor:=20.0 \
        log_path:=/tmp/fdi_log.mcap

Arguments: ``scenario`` (packaged name or file, default case3), ``seed`` (default -1: the
scenario's seed), ``real_time_factor`` (default 1.0), ``log_path`` (fdi_node MCAP log, default
none), ``use_sim_time`` (default true: fdi_node's clock, used for the MCAP log times, follows the
``/clock`` sim_node publishes at any real_time_factor), ``aggregator`` (default false: true also
starts diagnostic_aggregator's ``aggregator_node`` with ``config/diagnostic_aggregator.yaml``,
publishing the grouped statuses on ``/diagnostics_agg``).
Params files: ``config/sim_node.yaml`` and ``config/fdi.yaml``; the arguments override them.
"""

from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription

PACKAGE = "spacecraft_fdi"


def generate_launch_description() -> LaunchDescription:
    share = FindPackageShare(PACKAGE)
    sim_params = PathJoinSubstitution([share, "config", "sim_node.yaml"])
    fdi_params = PathJoinSubstitution([share, "config", "fdi.yaml"])
    scenario = LaunchConfiguration("scenario")
    seed = LaunchConfiguration("seed")
    rtf = LaunchConfiguration("real_time_factor")
    log_path = LaunchConfiguration("log_path")
    use_sim_time = LaunchConfiguration("use_sim_time")
    aggregator_params = PathJoinSubstitution([share, "config", "diagnostic_aggregator.yaml"])
    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value="case3",
                              description="packaged scenario name or scenario YAML file"),
        DeclareLaunchArgument("seed", default_value="-1",
                              description="simulation seed; -1 = the scenario's"),
        DeclareLaunchArgument("real_time_factor", default_value="1.0",
                              description="simulated seconds per wall second"),
        DeclareLaunchArgument("log_path", default_value="",
                              description="fdi_node MCAP log file ('' = none)"),
        DeclareLaunchArgument("use_sim_time", default_value="true",
                              description="fdi_node follows sim_node's /clock"),
        DeclareLaunchArgument("aggregator", default_value="false",
                              description="also run diagnostic_aggregator (/diagnostics_agg)"),
        Node(
            package="diagnostic_aggregator",
            executable="aggregator_node",
            output="screen",
            parameters=[aggregator_params],
            condition=IfCondition(LaunchConfiguration("aggregator")),
        ),
        Node(
            package=PACKAGE,
            executable="sim_node",
            name="sim_node",
            output="screen",
            parameters=[sim_params, {
                "scenario": scenario,
                "seed": ParameterValue(seed, value_type=int),
                "real_time_factor": ParameterValue(rtf, value_type=float),
                "wait_for_subscribers": 1,
                "use_sim_time": False,
            }],
        ),
        Node(
            package=PACKAGE,
            executable="fdi_node",
            name="fdi_node",
            output="screen",
            parameters=[fdi_params, {
                "log_path": log_path,
                "use_sim_time": ParameterValue(use_sim_time, value_type=bool),
            }],
        ),
    ])
