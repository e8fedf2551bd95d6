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
        found = {}
        for j in self.joints:
            if j.leg == leg and j.kind in ("hip", "knee"):
                found.setdefault(j.kind, j.name)        # the first of each kind, as the joint order lists them
        missing = [k for k in ("hip", "knee") if k not in found]
        if missing:
            raise DescriptionError(f"leg {leg!r} has no {' and no '.join(missing)} joint; every leg of {', '.join(LEG_ORDER)} "
                                   f"needs a joints[] entry with leg: {leg}, kind: hip and one with kind: knee")
        return found["hip"], found["knee"]


class DescriptionError(ValueError):
    """The robot description file is missing a key or holds a bad value."""


def _require(d: dict, key: str, where: str, path: Path):
    if not isinstance(d, dict) or key not in d:
        raise DescriptionError(f"{path}: missing key '{where}{key}'")
    return d[key]


@lru_cache(maxsize=None)
def load_description(path: str | None = None) -> RobotDescription:
    p = Path(path) if path else DESCRIPTION_FILE
    try:
        raw = yaml.safe_load(p.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise DescriptionError(f"cannot read robot description {p}: {exc}") from exc
    joints = []
    for j in _require(raw, "joints", "", p):
        lo, hi = (float(v) for v in _require(j, "range", "joints[].", p))
        if not lo < hi:
            raise DescriptionError(f"{p}: joint {j.get('name')!r} has range [{lo}, {hi}] with lower >= upper")
        joints.append(Joint(name=str(_require(j, "name", "joints[].", p)), kind=str(_require(j, "kind", "joints[].", p)),
                            lower=lo, upper=hi, leg=j.get("leg")))
    leg = _require(raw, "leg", "", p)
    legs = _require(raw, "legs", "", p)
    if tuple(legs) != LEG_ORDER:
        raise DescriptionError(f"{p}: legs must be listed in the order {LEG_ORDER}, got {tuple(legs)}")
    geometry = LegGeometry(
        thigh_length=float(_require(leg, "thigh_length", "leg.", p)),
        shank_length=float(_require(leg, "shank_length", "leg.", p)),
        neutral_radius=float(_require(leg, "neutral_radius", "leg.", p)),
        hips={name: tuple(float(v) for v in _require(legs[name], "hip", f"legs.{name}.", p)) for name in LEG_ORDER},
    )
    desc = RobotDescription(raw=raw, joints=tuple(joints), leg=geometry)
    for name in LEG_ORDER:              # every leg has its hip and knee: say so now, naming the file
        try:
            desc.leg_joints(name)
        except DescriptionError as exc:
            raise DescriptionError(f"{p}: {exc}") from None
    return desc
