"""ROS 2 launch: replay a JIGSAWS bag and publish the da Vinci model for RViz.

    ros2 launch launch_scripts/motion2vec_replay.launch.py bag:=bags/suturing_B001_3fps.mcap

`m2v` must be on PATH (or pass m2v:=/path/to/m2v). The player uses every network
interface here (--dds-network all) so that ROS 2 nodes on this host see it.
"""
from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

ROOT = Path(__file__).resolve().parents[1]


def generate_launch_description():
    urdf = (ROOT / "urdf" / "davinci.urdf").read_text()
    return LaunchDescription([
        DeclareLaunchArgument("bag", default_value=str(ROOT / "bags" / "suturing_B001_3fps.mcap")),
        DeclareLaunchArgument("rate", default_value="1.0"),
        DeclareLaunchArgument("m2v", default_value="m2v"),
        Node(package="robot_state_publisher", executable="robot_state_publisher",
             parameters=[{"robot_description": urdf}]),
        ExecuteProcess(cmd=[LaunchConfiguration("m2v"), "bag", "play", LaunchConfiguration("bag"),
                            "--rate", LaunchConfiguration("rate"), "--dds-network", "all"],
                       output="screen"),
    ])
