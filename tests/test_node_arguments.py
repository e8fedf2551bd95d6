"""Every node's `main` with ROS arguments rcl refuses: one `NODE: error:` line and exit 2, not
rclpy's UnknownROSArgsError / RCLError traceback (nermo_topics.startup.init_rclpy)."""
import importlib

import pytest

MAINS = {"sim_node": "nermo_sim.sim_node", "serial_bridge": "nermo_sim.serial.bridge_node",
         "perception_node": "nermo_perception.perception_node", "decoder_node": "nermo_policy.decoder_node",
         "policy_node": "nermo_policy.policy_node"}


@pytest.mark.parametrize("node", MAINS)
@pytest.mark.parametrize("ros_args, says", [(["--badflag"], "unknown ROS arguments ['--badflag']"),
                                            (["-p", "terrain"], "Couldn't parse parameter override rule")])
def test_bad_ros_arguments_are_one_error_line(capfd, node, ros_args, says):
    main = importlib.import_module(MAINS[node]).main
    assert main([node, "--ros-args", *ros_args]) == 2
    ours = [line for line in capfd.readouterr().err.splitlines() if line.startswith(f"{node}:")]
    assert len(ours) == 1 and ours[0].startswith(f"{node}: error: ") and says in ours[0], ours
