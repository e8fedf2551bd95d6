"""The NeRmo stack for a real ROS 2 Jazzy install (`ros2 launch nermo_policy nermo_stack.launch.py`).

The same four nodes with the same parameters as `./nermo up` (tools/nermo_cli/commands/up.py):

    ros2 launch nermo_policy nermo_stack.launch.py terrain:=ramp:slope_deg=10 policy:=/path/to/run
    ros2 launch nermo_policy nermo_stack.launch.py via_bridge:=true port:=/dev/ttyUSB0   # the real robot
    ros2 launch nermo_policy nermo_stack.launch.py real_time_factor:=0 lockstep:=true   # = ./nermo up --real-time-factor 0

policy: a run directory, .zip or .npz, or 'open-loop' (the baseline). Only the path given is
loaded; SB3 .zip files are pickles: load only files you trust (or export to .npz).
via_bridge:=true replaces sim_node by serial_bridge (the robot's clock drives /clock with
publish_clock, as `./nermo up --via-bridge` does). Not runnable on the development machines
(launch is not installed there); tests/test_launch_file.py checks every package/executable
named here exists in the built workspace. No episode monitor: stop with Ctrl-C.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    arg = LaunchConfiguration
    args = [
        DeclareLaunchArgument("terrain", default_value="ramp:slope_deg=10", description="terrain spec (sim_node)"),
        DeclareLaunchArgument("seed", default_value="0", description="simulation seed"),
        DeclareLaunchArgument("real_time_factor", default_value="1.0", description="1 real time, 0 as fast as possible"),
        DeclareLaunchArgument("lockstep", default_value="false",
                              description="true: sim_node steps once per servo command (what ./nermo up "
                                          "--real-time-factor 0 runs: exact ticks at the stack's own pace)"),
        DeclareLaunchArgument("policy", default_value="open-loop", description="run dir, .zip, .npz or open-loop"),
        DeclareLaunchArgument("gait", default_value="",
                              description="decoder footfall pattern; '' = the one the policy was trained with "
                                          "(its config.yaml 'gait', as ./nermo up), else the terrain task's"),
        DeclareLaunchArgument("via_bridge", default_value="false", description="serial_bridge instead of sim_node"),
        DeclareLaunchArgument("port", default_value="/dev/ttyUSB0", description="serial port of the robot"),
        DeclareLaunchArgument("baud", default_value="460800", description="serial baud rate"),
    ]
    sim_time = {"use_sim_time": True}
    listeners = ["perception_node", "policy_node", "decoder_node"]   # the clock source starts once they listen
    nodes = [
        Node(package="nermo_perception", executable="perception_node", name="perception_node", output="screen",
             parameters=[sim_time]),
        Node(package="nermo_policy", executable="policy_node", name="policy_node", output="screen",
             parameters=[sim_time, {"policy": arg("policy"), "deterministic": True}]),
        Node(package="nermo_policy", executable="decoder_node", name="decoder_node", output="screen",
             # the policy too, so that gait '' resolves to the policy's training gait (decoder_node.resolve_gait)
             parameters=[sim_time, {"start_mode": "stand", "terrain": arg("terrain"), "gait": arg("gait"),
                                    "policy": arg("policy")}]),
        Node(package="nermo_sim", executable="sim_node", name="sim_node", output="screen",
             condition=UnlessCondition(arg("via_bridge")),
             parameters=[{"terrain": arg("terrain"), "seed": arg("seed"), "real_time_factor": arg("real_time_factor"),
                          "lockstep": arg("lockstep"), "start_mode": "center", "wait_for_subscribers": True,
                          "wait_for_nodes": listeners}]),
        Node(package="nermo_sim", executable="serial_bridge", name="serial_bridge", output="screen",
             condition=IfCondition(arg("via_bridge")),
             parameters=[{"port": arg("port"), "baud": arg("baud"), "publish_clock": True,
                          "wait_for_nodes": listeners}]),
    ]
    return LaunchDescription(args + nodes)
