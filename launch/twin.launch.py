"""ros2 launch ris_twin twin.launch.py [bag:=PATH] [rate:=1.0] [output:=DIR] [run_id:=ID] [view:=spawn|web|URL]
[view_save:=RUN.rrd]: table source, twin, recorder and viewer (markers on /ris/twin/markers; a live Rerun view).

Parameters come from share/ris_twin/msg_config/params/{table_source,twin}.yaml; ``bag`` switches the
source from simulation to replay, ``rate`` sets its speed (0 = as fast as the twin keeps up). The
three nodes share one run id (default: a new UUID per launch), so they ignore any other run on the
domain; the source waits for the twin's readiness before its first sample.
"""
import os
import uuid

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description():
    """The three nodes of the live twin."""
    share = get_package_share_directory("ris_twin")
    params = os.path.join(share, "msg_config", "params")
    bag, rate, output = LaunchConfiguration("bag"), LaunchConfiguration("rate"), LaunchConfiguration("output")
    run = LaunchConfiguration("run_id")
    view, view_save = LaunchConfiguration("view"), LaunchConfiguration("view_save")
    return LaunchDescription([
        DeclareLaunchArgument("bag", default_value="", description="MCAP bag to replay (empty: simulate)"),
        DeclareLaunchArgument("rate", default_value="1.0", description="speed factor; 0 = as fast as possible"),
        DeclareLaunchArgument("output", default_value="ris_bag", description="recorder output (dir or .mcap)"),
        DeclareLaunchArgument("run_id", default_value="r" + uuid.uuid4().hex, description="the run's id (default: new)"),
        DeclareLaunchArgument("forecast", default_value="false", description="impact forecast (docs/forecast.md)"),
        DeclareLaunchArgument("drive", default_value="", description="the forecast's drive: a motion spec (empty: the run's)"),
        DeclareLaunchArgument("view", default_value="", description="live Rerun view: '' none, spawn, web or a URL"),
        DeclareLaunchArgument("view_save", default_value="", description="also save the live view to this .rrd"),
        Node(package="ris_twin", executable="viewer", name="viewer", output="screen",
             parameters=[os.path.join(params, "viewer.yaml"), {"run_id": ParameterValue(run, value_type=str),
                                                               "view": view, "save": view_save}]),
        Node(package="ris_twin", executable="recorder", name="ris_recorder", output="screen",
             parameters=[{"output": output, "run_id": ParameterValue(run, value_type=str)}]),
        Node(package="ris_twin", executable="twin", name="twin", output="screen",
             parameters=[os.path.join(params, "twin.yaml"), {"forecast": ParameterValue(LaunchConfiguration("forecast"), value_type=bool),
                                                             "drive": LaunchConfiguration("drive"), "run_id": ParameterValue(run, value_type=str),
                                                             "wait_for_subscribers": 1}]),
        Node(package="ris_twin", executable="table_source", name="table_source", output="screen",
             parameters=[os.path.join(params, "table_source.yaml"),
                         {"bag": bag, "rate": ParameterValue(rate, value_type=float),
                          "wait_for_subscribers": 2, "wait_for_twin": True,
                          "run_id": ParameterValue(run, value_type=str)}]),
    ])
