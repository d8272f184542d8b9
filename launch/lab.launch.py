"""ros2 launch ris_twin lab.launch.py [port:=25000] [map:=PATH] [bind:=127.0.0.1] [preset:=single]
[direction:=side-to-side] [output:=DIR] [run_id:=ID] [view:=spawn|web|URL]: the lab's DAQ stream in.

The Simulink model sends its UDP datagrams to ``bind:port`` (127.0.0.1 unless given; the lab NIC's
address is an explicit choice); ``udp_source`` turns them into the contract's input blocks through the
channel map (default the thesis' 11 channels, msg_config/daq/thesis_11ch.yaml), and the twin, the
recorder and the viewer run as in twin.launch.py. The platform and the loading direction of the test
come from ``preset`` and ``direction`` (the DAQ does not carry them). See README, "Connect your lab".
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
    """udp_source, twin, recorder and viewer of one run."""
    share = get_package_share_directory("ris_twin")
    params = os.path.join(share, "msg_config", "params")
    arg = LaunchConfiguration
    run = ParameterValue(arg("run_id"), value_type=str)
    platform = {"preset": arg("preset"), "direction": arg("direction")}
    return LaunchDescription([
        DeclareLaunchArgument("port", default_value="25000", description="UDP port the DAQ sends to"),
        DeclareLaunchArgument("bind", default_value="127.0.0.1", description="address the socket binds to"),
        DeclareLaunchArgument("map", default_value="", description="channel map YAML (empty: the thesis' 11 channels)"),
        DeclareLaunchArgument("preset", default_value="single", description="platform preset of the test"),
        DeclareLaunchArgument("direction", default_value="side-to-side", description="loading direction of the test"),
        DeclareLaunchArgument("output", default_value="ris_bag", description="recorder output (dir or .mcap)"),
        DeclareLaunchArgument("run_id", default_value="r" + uuid.uuid4().hex, description="the run's id (default: new)"),
        DeclareLaunchArgument("forecast", default_value="false", description="impact forecast (docs/forecast.md)"),
        DeclareLaunchArgument("drive", default_value="", description="the forecast's drive: a motion spec (empty: the run's)"),
        DeclareLaunchArgument("view", default_value="", description="live Rerun view: '' none, spawn, web or a URL"),
        Node(package="ris_twin", executable="recorder", name="ris_recorder", output="screen",
             parameters=[{"output": arg("output"), "run_id": run}]),
        Node(package="ris_twin", executable="viewer", name="viewer", output="screen",
             parameters=[os.path.join(params, "viewer.yaml"), {"run_id": run, "view": arg("view")}]),
        Node(package="ris_twin", executable="twin", name="twin", output="screen",
             parameters=[os.path.join(params, "twin.yaml"), {"forecast": ParameterValue(LaunchConfiguration("forecast"), value_type=bool),
                                                             "drive": LaunchConfiguration("drive"), **platform, "run_id": run, "wait_for_subscribers": 1}]),
        Node(package="ris_twin", executable="udp_source", name="udp_source", output="screen",
             parameters=[os.path.join(params, "udp_source.yaml"),
                         {**platform, "run_id": run, "map": arg("map"), "bind": arg("bind"),
                          "port": ParameterValue(arg("port"), value_type=int), "wait_for_subscribers": 2,
                          "wait_for_twin": True}]),
    ])
