"""Every nermo_msgs type survives a round trip through rclpy.serialization (CDR)."""
import math
import random

import pytest
from rclpy.serialization import deserialize_message, serialize_message

import nermo_msgs.msg as msgs
import nermo_msgs.srv as srvs


def message_to_ordereddict(msg):
    """Nested dict of a message's fields (rosidl_runtime_py is not on PyPI)."""
    out = {}
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if hasattr(value, "get_fields_and_field_types"):
            value = message_to_ordereddict(value)
        elif hasattr(value, "tolist"):
            value = value.tolist()
        out[name] = value
    return out


MESSAGE_TYPES = [msgs.SineFeatures, msgs.EnvFeatures, msgs.FootPolarAction, msgs.StrideEvent,
                 srvs.ResetSimulation.Request, srvs.ResetSimulation.Response]


def fill(msg, rng):
    """Put a random, non-default value into every field (recursively)."""
    for name, typ in msg.get_fields_and_field_types().items():
        value = getattr(msg, name)
        if typ in ("double", "float"):
            setattr(msg, name, rng.uniform(-1e3, 1e3))
        elif typ.startswith("uint"):
            setattr(msg, name, rng.randint(1, 2 ** 8 - 1))
        elif typ.startswith("int"):
            setattr(msg, name, rng.randint(-100, 100))
        elif typ == "boolean":
            setattr(msg, name, True)
        elif typ == "string":
            setattr(msg, name, "stairs:step_height=%.3f" % rng.random())
        elif typ.startswith("double["):
            setattr(msg, name, [rng.uniform(-5, 5) for _ in range(len(value))])
        elif hasattr(value, "get_fields_and_field_types"):
            fill(value, rng)
        else:
            raise AssertionError(f"test does not know how to fill {name}: {typ}")
    return msg


@pytest.mark.parametrize("msg_type", MESSAGE_TYPES, ids=lambda t: t.__qualname__)
def test_round_trip(msg_type):
    original = fill(msg_type(), random.Random(7))
    data = serialize_message(original)
    copy = deserialize_message(data, msg_type)
    assert message_to_ordereddict(copy) == message_to_ordereddict(original)
    assert copy == original
    # and the filled message really differs from the default one
    assert message_to_ordereddict(copy) != message_to_ordereddict(msg_type())


def test_leg_order_constants():
    assert (msgs.FootPolarAction.LF, msgs.FootPolarAction.RF, msgs.FootPolarAction.LH, msgs.FootPolarAction.RH) == (0, 1, 2, 3)


def test_nan_survives_serialization():
    m = msgs.SineFeatures(amplitude_1=math.nan)
    assert math.isnan(deserialize_message(serialize_message(m), msgs.SineFeatures).amplitude_1)
