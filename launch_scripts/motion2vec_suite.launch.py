"""ROS 2 launch: the Motion2Vec online suite (embedder, segmenter, pose) with
launch_scripts/suite_params.yaml, robot_state_publisher with urdf/davinci.urdf, and
optionally a bag played into it.

    ros2 launch launch_scripts/motion2vec_suite.launch.py [bag:=bags/suturing_B001_3fps.mcap] \
        [look_ahead:=8] [model:=models/suturing-quick] [bin_dir:=<cargo target>/debug] \
        [image_reliability:=reliable|best_effort]

image_reliability is what the embedder's image subscriptions request: by default RELIABLE
when a bag is played (a lossless replay) and BEST_EFFORT without one, so that a live camera
publishing with the sensor-data QoS (BEST_EFFORT) is heard as well as a RELIABLE one
(docs/suite.md, "QoS").

The nodes are this repository's binaries (not an ament package): bin_dir defaults to
this clone's target/debug (build them first: `cargo build -p m2v-nodes --bins`). They join every interface
(ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET) so that ROS 2 nodes on this host see them;
`ros2 param` reaches their parameter services over rmw_fastrtps (ROS 2's default), not
over rmw_cyclonedds (ros2-client serves them with Fast DDS's request/reply mapping): there,
set parameters in the YAML file or with `-p name:=value` instead.
"""
from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, SetEnvironmentVariable
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node

ROOT = Path(__file__).resolve().parents[1]


def suite_node(name, extra=()):
    exe = PythonExpression(["'", LaunchConfiguration("bin_dir"), f"/{name}'"])
    return ExecuteProcess(
        cmd=[exe, "--ros-args", "--params-file", LaunchConfiguration("params"),
             "-p", ["model:=", LaunchConfiguration("model")], *extra],
        name=name, output="screen")


def image_qos_args():
    """-p overrides of the four image subscriptions' reliability (after the params file)."""
    reliability = PythonExpression([
        "'", LaunchConfiguration("image_reliability"), "' or ('reliable' if '",
        LaunchConfiguration("bag"), "' else 'best_effort')"])
    args = []
    for side in ("left", "right"):
        for topic in (f"/stereo/{side}/image_raw", f"/stereo/{side}/image_raw/compressed"):
            args += ["-p", [f"qos_overrides.{topic}.subscription.reliability:=", reliability]]
    return args


def generate_launch_description():
    urdf = (ROOT / "urdf" / "davinci.urdf").read_text()
    return LaunchDescription([
        DeclareLaunchArgument("bag", default_value=""),
        DeclareLaunchArgument("rate", default_value="1.0"),
        DeclareLaunchArgument("look_ahead", default_value="0"),
        DeclareLaunchArgument("model", default_value=str(ROOT / "models" / "suturing-quick")),
        DeclareLaunchArgument("params", default_value=str(ROOT / "launch_scripts" / "suite_params.yaml")),
        DeclareLaunchArgument("bin_dir", default_value=str(ROOT / "target" / "debug")),
        DeclareLaunchArgument("image_reliability", default_value=""),
        SetEnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET"),
        Node(package="robot_state_publisher", executable="robot_state_publisher",
             parameters=[{"robot_description": urdf}]),
        suite_node("embedder", image_qos_args()),
        suite_node("segmenter", ["-p", ["look_ahead:=", LaunchConfiguration("look_ahead")]]),
        suite_node("pose"),
        ExecuteProcess(
            cmd=[PythonExpression(["'", LaunchConfiguration("bin_dir"), "/m2v'"]), "bag", "play",
                 LaunchConfiguration("bag"), "--rate", LaunchConfiguration("rate"),
                 "--dds-network", "all", "--wait-for-subscribers", "30"],
            condition=IfCondition(PythonExpression(["'", LaunchConfiguration("bag"), "' != ''"])),
            output="screen"),
    ])
