"""Loader for the robot description (models/nermo/robot.yaml), the single source of truth.

Importable without rclpy or MuJoCo: the decoder's IK and the serial bridge read it too.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import yaml

DESCRIPTION_FILE = Path(__file__).resolve().parent / "models" / "nermo" / "robot.yaml"
LEG_ORDER = ("LF", "RF", "LH", "RH")


@dataclass(frozen=True)
class Joint:
    name: str
    kind: str           # hip | knee | spine | head | tail
    lower: float        # [rad]
    upper: float        # [rad]
    leg: str | None = None


@dataclass(frozen=True)
class LegGeometry:
    thigh_length: float
    shank_length: float
    neutral_radius: float
    hips: dict          # leg name -> (x, y, z) hip position in the trunk frame [m]


@dataclass(frozen=True)
class RobotDescription:
    raw: dict
    joints: tuple[Joint, ...]
    leg: LegGeometry

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    def joint(self, name: str) -> Joint:
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(f"unknown joint {name!r}; joints are {', '.join(self.joint_names)}")

    def leg_joints(self, leg: str) -> tuple[str, str]:
        """(hip, knee) joint names of a leg."""
        hip = next(j.name for j in self.joints if j.leg == leg and j.kind == "hip")
        knee = next(j.name for j in self.joints if j.leg == leg and j.kind == "knee")
        return hip, knee


class DescriptionError(ValueError):
    """The robot description file is missing a key or holds a bad value."""


def _require(d: dict, key: str, where: str):
    if not isinstance(d, dict) or key not in d:
        raise DescriptionError(f"{DESCRIPTION_FILE}: missing key '{where}{key}'")
    return d[key]


@lru_cache(maxsize=None)
def load_description(path: str | None = None) -> RobotDescription:
    p = Path(path) if path else DESCRIPTION_FILE
    try:
        raw = yaml.safe_load(p.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise DescriptionError(f"cannot read robot description {p}: {exc}") from exc
    joints = []
    for j in _require(raw, "joints", ""):
        lo, hi = (float(v) for v in _require(j, "range", "joints[]."))
        if not lo < hi:
            raise DescriptionError(f"{p}: joint {j.get('name')!r} has range [{lo}, {hi}] with lower >= upper")
        joints.append(Joint(name=str(_require(j, "name", "joints[].")), kind=str(_require(j, "kind", "joints[].")),
                            lower=lo, upper=hi, leg=j.get("leg")))
    leg = _require(raw, "leg", "")
    legs = _require(raw, "legs", "")
    if tuple(legs) != LEG_ORDER:
        raise DescriptionError(f"{p}: legs must be listed in the order {LEG_ORDER}, got {tuple(legs)}")
    geometry = LegGeometry(
        thigh_length=float(_require(leg, "thigh_length", "leg.")),
        shank_length=float(_require(leg, "shank_length", "leg.")),
        neutral_radius=float(_require(leg, "neutral_radius", "leg.")),
        hips={name: tuple(float(v) for v in _require(legs[name], "hip", f"legs.{name}.")) for name in LEG_ORDER},
    )
    return RobotDescription(raw=raw, joints=tuple(joints), leg=geometry)
