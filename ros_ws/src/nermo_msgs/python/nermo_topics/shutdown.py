"""How every node tells "I was asked to stop" from "I failed" while it spins.

Ctrl-C (or the launcher's SIGINT) makes rclpy shut its context down from the signal handler.
Usually the spinning executor then sees `ok()` false, or raises KeyboardInterrupt or
ExternalShutdownException. But when the signal lands between the executor's `ok()` check and
the wait set it builds next, rcl refuses the dead context and rclpy raises a plain RCLError
("failed to initialize wait set: the given context is not valid"), and a node that caught only
the first two ended with a traceback and exit code 1 after a clean stop. An RCLError while the
context is no longer ok is that shutdown; with the context still ok it is a real error. The
same holds for the plain RuntimeError a subscription's take_message raised once when the
context went down under it ("Unable to convert call argument '0' to Python object": the
serial bridge, 1 stop in 8 beside a busy reader thread).
rclpy is imported lazily, so this module stays importable without it.
"""
from __future__ import annotations


def is_shutdown(exc: BaseException, context=None) -> bool:
    """True if `exc`, raised while spinning, means the node was asked to stop: Ctrl-C, rclpy's
    external shutdown, or an RCLError (or other RuntimeError) raised because `context` (default:
    rclpy's) was shut down."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    if isinstance(exc, (KeyboardInterrupt, ExternalShutdownException)):
        return True
    return isinstance(exc, RuntimeError) and not rclpy.ok(context=context)     # RCLError is one


def spin_until_shutdown(node) -> None:
    """`rclpy.spin(node)` until the node is asked to stop (`is_shutdown`); any other error is
    raised as it is."""
    import rclpy
    try:
        rclpy.spin(node)
    except BaseException as exc:            # noqa: B036 - KeyboardInterrupt is one of the stops
        if not is_shutdown(exc, node.context):
            raise


def spin_then_close(node) -> int:
    """A node's main loop: `spin_until_shutdown(node)`, then destroy the node and shut rclpy's
    default context down (also when spinning failed). Returns the exit code of a clean stop, 0."""
    import rclpy
    try:
        spin_until_shutdown(node)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
