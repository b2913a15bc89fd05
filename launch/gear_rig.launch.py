"""Launch the gear rig node (rclpy side) with its parameter file, optional recording and viewer.

    ros2 launch gear_rig_sim gear_rig.launch.py
    ros2 launch gear_rig_sim gear_rig.launch.py params_file:=/path/to/gear_rig.yaml \
        record:=/tmp/run.mcap rerun:=spawn
    ros2 launch gear_rig_sim gear_rig.launch.py lifecycle:=true

Arguments:
    params_file  a ROS 2 params file (default: the packaged config/gear_rig.yaml, paper Table 1)
    record       an MCAP file to record the rig's topics to ('' = no recording)
    rerun        Rerun viewer mode: spawn, serve[:[ADDRESS:]PORT] (web), save:FILE.rrd, connect[:URL] ('': none)
    namespace    the node's namespace (default: none)
    lifecycle    'true': a managed node (launch_ros LifecycleNode, gear_rig_node --lifecycle),
                 started unconfigured; configure and activate it through its change_state service

Kept minimal on purpose: there are no wheels of ROS 2's launch packages, so this file is only
compiled by the test suite, never run there. What it starts is the command the tests do run:
`gear_rig_node --ros-args --params-file FILE [-r __ns:=/NS]` (plus `--record`, `--rerun`,
`--lifecycle`), exercised across processes in test/test_transport_rclpy.py and
test/test_lifecycle.py.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode, Node

from launch import LaunchDescription


def _node(context, *args, **kwargs):
    """The node, with --record/--rerun only when their arguments are set."""
    extra = []
    record = LaunchConfiguration("record").perform(context)
    rerun = LaunchConfiguration("rerun").perform(context)
    if record:
        extra += ["--record", record]
    if rerun:
        extra += ["--rerun", rerun]
    managed = LaunchConfiguration("lifecycle").perform(context).lower() in ("true", "1", "yes")
    if managed:
        extra.append("--lifecycle")
    params_file = LaunchConfiguration("params_file").perform(context)
    node_class = LifecycleNode if managed else Node
    return [
        node_class(
            package="gear_rig_sim",
            executable="gear_rig_node",
            name="gear_rig",
            namespace=LaunchConfiguration("namespace"),
            parameters=[params_file],
            arguments=extra,
            output="screen",
            emulate_tty=True,
        )
    ]


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory("gear_rig_sim"), "config", "gear_rig.yaml")
    return LaunchDescription([
        DeclareLaunchArgument("params_file", default_value=default_params, description="ROS 2 params file"),
        DeclareLaunchArgument("record", default_value="", description="MCAP file to record to ('' = off)"),
        DeclareLaunchArgument("rerun", default_value="",
            description="Rerun mode: spawn | serve[:[ADDRESS:]PORT] | save:FILE.rrd | connect[:URL]"),
        DeclareLaunchArgument("namespace", default_value="", description="node namespace"),
        DeclareLaunchArgument("lifecycle", default_value="false",
            description="true: a managed node, started unconfigured (configure/activate via change_state)"),
        OpaqueFunction(function=_node),
    ])
