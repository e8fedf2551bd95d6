"""/servo_commands validation: one rule for sim_node and serial_bridge.

The two stand for the robot on the same topic, so a command must be judged alike by both
(the stack behaves the same when the bridge replaces the simulation). A JointState command
names joints and gives their position targets; it is applied whole or not at all:

- `malformed`: the name and position arrays differ in length, or are empty;
- `duplicate`: a joint is named more than once;
- `unknown_name`: a name that is not one of robot.yaml's joints;
- `not_finite`: a NaN or infinite position.

Joints a command does not name keep their last target; targets outside the joint limits are
clamped by the node (and counted there). ROS-free, so it is tested on its own.
"""
from __future__ import annotations

import math

KINDS = ("malformed", "duplicate", "unknown_name", "not_finite")


def command_problem(names, positions, joint_index) -> tuple[str, str] | None:
    """None if the command may be applied, else (kind, a sentence naming what is wrong and
    what is allowed); kind is one of KINDS, checked in that order. joint_index: the node's
    {joint name: index} in robot.yaml's order (a set-like lookup: this runs at 100 Hz)."""
    names, positions = list(names), list(positions)
    if len(names) != len(positions) or not names:
        return "malformed", (f"servo command with {len(names)} names and {len(positions)} positions; "
                             "position[i] is the target of name[i], and at least one joint is needed")
    if len(set(names)) != len(names):
        twice = sorted({n for n in names if names.count(n) > 1})
        return "duplicate", f"servo command naming a joint more than once: {', '.join(twice)}"
    unknown = [n for n in names if n not in joint_index]
    if unknown:
        return "unknown_name", (f"servo command naming unknown joints {', '.join(map(repr, unknown))}; "
                                f"joints are {', '.join(joint_index)}")
    bad = [n for n, q in zip(names, positions) if not math.isfinite(float(q))]
    if bad:
        return "not_finite", f"servo command with NaN or infinite targets for {', '.join(bad)}; targets must be finite [rad]"
    return None
