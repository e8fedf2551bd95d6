"""A node stopped by Ctrl-C ends with exit code 0, even when the signal lands inside rclpy's spin.

The race of the demo's "node 'decoder' ended with exit code 1 when stopped": the SIGINT handler
shuts the context down after the executor checked `ok()` and before it built its wait set, and
rcl answers with an RCLError. Here `rclpy.spin` is replaced by exactly that order of events with
real rclpy: the context is shut down, then the node's executor is spun once, which raises rcl's
own RCLError (nermo_topics.shutdown).
"""
import os
import tty

import pytest

import rclpy
import serial  # noqa: F401  (a pinned requirement: missing is a failure, not a skip)
from rclpy._rclpy_pybind11 import RCLError  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from nermo_topics.shutdown import is_shutdown  # noqa: E402

pytestmark = pytest.mark.system


def _spin_once_after(shutdown: bool):
    """A stand-in for rclpy.spin: (optionally) the signal handler's shutdown, then one real spin."""
    def spin(node, executor=None):
        ex = SingleThreadedExecutor(context=node.context)
        ex.add_node(node)
        if shutdown:
            rclpy.shutdown()                # the nodes' mains run in rclpy's default context
        ex.spin_once(timeout_sec=0.05)
        raise RCLError("failed to initialize wait set: stand-in for a real rcl failure")   # context still ok
    return spin


NODES = ["decoder_node", "perception_node", "policy_node", "serial_bridge"]


@pytest.fixture
def node_main():
    """(main, argv) of a node by name; the serial bridge gets a pseudo-terminal for a robot."""
    from nermo_perception import perception_node
    from nermo_policy import decoder_node, policy_node
    from nermo_sim.serial import bridge_node
    master, slave = os.openpty()
    tty.setraw(slave)
    mains = {"decoder_node": decoder_node.main, "perception_node": perception_node.main,
             "policy_node": policy_node.main, "serial_bridge": bridge_node.main}

    def get(name):
        argv = [name] + (["--ros-args", "-p", f"port:={os.ttyname(slave)}"] if name == "serial_bridge" else [])
        return mains[name], argv
    yield get
    os.close(master)
    os.close(slave)


@pytest.mark.parametrize("name", NODES)
def test_a_shutdown_inside_spin_is_a_clean_stop(monkeypatch, node_main, name):
    main, argv = node_main(name)
    monkeypatch.setattr(rclpy, "spin", _spin_once_after(shutdown=True))
    assert main(argv) == 0
    assert not rclpy.ok()


@pytest.mark.parametrize("name", NODES)
def test_an_rcl_error_with_the_context_alive_is_not_swallowed(monkeypatch, node_main, name):
    main, argv = node_main(name)
    monkeypatch.setattr(rclpy, "spin", _spin_once_after(shutdown=False))
    with pytest.raises(RCLError, match="stand-in"):
        main(argv)
    assert not rclpy.ok()                   # main still shut its context down


def test_is_shutdown_tells_stops_from_failures(ros_context):
    from rclpy.executors import ExternalShutdownException
    assert is_shutdown(KeyboardInterrupt(), ros_context)
    assert is_shutdown(ExternalShutdownException(), ros_context)
    assert not is_shutdown(ValueError("bad"), ros_context)
    assert not is_shutdown(RCLError("rcl failed"), ros_context)       # the context is fine: a real error
    assert not is_shutdown(RuntimeError("Unable to convert call argument '0' to Python object"), ros_context)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    rclpy.shutdown(context=context)
    # what take_message raised once in the serial bridge when the context went down under it
    assert is_shutdown(RuntimeError("Unable to convert call argument '0' to Python object"), context)
    assert not is_shutdown(ValueError("bad"), context)


def test_rcl_error_of_a_dead_context_is_a_shutdown():
    """No stand-in: rcl's own error from a shut-down context, raised inside a real executor."""
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("shutdown_probe", context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    rclpy.shutdown(context=context)
    with pytest.raises(RCLError) as raised:
        ex.spin_once(timeout_sec=0.05)
    assert is_shutdown(raised.value, context)
    node.destroy_node()
