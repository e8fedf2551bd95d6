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


CLASSES = {"sim_node": ("SimNode", "real_time_factr", "real_time_factor"),           # in MAINS[node]
           "serial_bridge": ("SerialBridge", "prot", "port"),
           "perception_node": ("PerceptionNode", "rate_hzz", "rate_hz"),
           "decoder_node": ("DecoderNode", "start_mod", "start_mode"),
           "policy_node": ("PolicyNode", "polciy", "policy")}


@pytest.mark.parametrize("node", CLASSES)
def test_a_misspelt_parameter_is_named_in_a_warning_not_silently_ignored(capfd, node):
    """rclpy drops a `-p NAME:=VALUE` the node never declares: each node names it once, with the
    declared name it is closest to, and runs on (nermo_topics.params.warn_unknown_parameters)."""
    import rclpy
    cls, typo, meant = CLASSES[node]
    context = rclpy.Context()
    rclpy.init(args=[node, "--ros-args", "-p", f"{typo}:=1", "-p", "zzz_not_a_parameter:=true"], context=context)
    try:
        instance = getattr(importlib.import_module(MAINS[node]), cls)(context=context)
        try:
            assert instance.unknown_parameters == sorted([typo, "zzz_not_a_parameter"])
            assert not instance.has_parameter(typo)
        finally:
            instance.destroy_node()
    finally:
        context.try_shutdown()
    warnings = [line for line in capfd.readouterr().err.splitlines() if "unknown parameters" in line]
    assert len(warnings) == 1, warnings
    assert f"{typo} (did you mean {meant}?)" in warnings[0] and "zzz_not_a_parameter ignored" in warnings[0]
    assert f"{node}'s parameters are " in warnings[0] and meant in warnings[0].split("parameters are ")[1]


@pytest.mark.parametrize("node", MAINS)
@pytest.mark.parametrize("flag", ["--help", "-h"])
def test_help_before_ros_args_prints_the_node_doc_and_starts_nothing(capfd, node, flag):
    """rclpy ignores a `--help` before `--ros-args` and would start the node; it prints the node's
    docstring (what it publishes, its parameters) and exits 0 instead."""
    module = importlib.import_module(MAINS[node])
    assert module.main([node, flag, "--ros-args", "-p", "seed:=1"]) == 0
    out = capfd.readouterr().out
    assert out.startswith(f"usage: {node} [--ros-args") and module.__doc__.strip().splitlines()[0] in out
    assert "after --ros-args: -p NAME:=VALUE" in out and "parameter" in out.lower()
