"""nermo_topics.stamps: float seconds -> (sec, nanosec) floors, rounds and carries."""
import math

import pytest

from nermo_topics.stamps import to_msg_parts, to_nanoseconds, to_seconds


@pytest.mark.parametrize("t, parts", [
    (0.0, (0, 0)),
    (1.5, (1, 500_000_000)),
    (sum([0.01] * 300), (3, 0)),            # 2.99999999999998: rounds up into the next second
    (2.9999999996, (3, 0)),
    (2.9999999994, (2, 999_999_999)),
    (-0.25, (-1, 750_000_000)),             # floor, so nanosec stays in [0, 1e9)
])
def test_parts_floor_round_and_carry(t, parts):
    assert to_msg_parts(t) == parts


def test_round_trip_within_half_a_nanosecond():
    for k in range(2000):
        t = 1000.0 + k * 0.01
        sec, ns = to_msg_parts(t)
        assert 0 <= ns < 1_000_000_000
        assert abs(to_seconds(type("T", (), {"sec": sec, "nanosec": ns})) - t) <= 0.5e-9 + 1e-12


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_is_refused(bad):
    with pytest.raises(ValueError, match="finite"):
        to_msg_parts(bad)


def test_nanoseconds_are_exact_where_a_float_would_round():
    from types import SimpleNamespace
    big = SimpleNamespace(sec=4_000_000_000, nanosec=1)      # 4e18 + 1 ns: beyond a float's 53 bits
    assert to_nanoseconds(big) == 4_000_000_000_000_000_001
    assert to_nanoseconds(SimpleNamespace(sec=2, nanosec=999_999_999)) == 2_999_999_999
