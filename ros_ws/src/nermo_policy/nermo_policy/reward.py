"""The paper's multifunctional reward (Section IV-C, eqs. re_all, reward_ge, penalty),
driven by a YAML task file per terrain family (config/tasks/<family>.yaml, one per nermo_sim.terrain.TERRAINS).

    R = P_f                                   if |omega_d| > omega_f (or the trunk tipped over)
        sum_{s required} r(s) + L0 + L1       else
    r(s) = k * (sigmoid(alpha * (s + beta)) - gamma)
    L0 = -1 (heading.loss) if theta_d > theta_u, else 0
    L1 = -k' * (|l_x| + delta)^alpha' + beta'
    L2 = -k_r * max(0, omega_d - onset)^2    (optional 'rocking' section; our addition, not the paper's)

Signals are ground truth over one stride (docs/reward.md), as rates per stride (the RL
timestep; the evaluation counts strides, not seconds): forward_velocity = progress along
the intended path [m/stride]; upward_velocity = rise of the trunk [m/stride]; yaw_rate =
wrapped yaw change [rad/stride]; theta_d = |yaw change
minus the intended path's heading change| between two stride boundaries [rad]; l_x =
lateral offset from the intended line at the stride's end [m] (the paper's x axis is our
lateral axis, docs/ARCHITECTURE.md); omega_d = largest |roll rate| (body x) in the stride.
numpy/yaml only, no ROS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import ClassVar
from pathlib import Path

import yaml

from nermo_policy.decoder import GAITS
from nermo_policy.paths import tasks_dir
from nermo_sim.terrain import FAMILIES_WITH_PLATFORM, TERRAINS

SIGNALS = ("forward_velocity", "upward_velocity", "yaw_rate")
SUB_REWARD_KEYS = ("k", "alpha", "beta", "gamma")

# section -> key -> (type, required). Types: float (int accepted), int, str.
SCHEMA: dict[str, dict[str, tuple]] = {
    "fall": {"roll_rate": (float, True), "tilt": (float, True), "penalty": (float, True)},
    "heading": {"threshold": (float, True), "loss": (float, True)},
    "drift": {"k": (float, True), "delta": (float, True), "alpha": (float, True), "beta": (float, True)},
    "episode": {"success_progress": (float, True), "max_lateral_offset": (float, True),
                "max_strides": (int, True), "goal": (str, True)},
}
# optional sections (absent = that loss is not part of the task): section -> its loss class,
# registered below the classes; SCHEMA and OPTIONAL_SECTIONS follow OPTIONAL_LOSSES
OPTIONAL_LOSSES: dict[str, type] = {}
GAIT_NAMES = tuple(GAITS)              # the footfall patterns a task file may name
GOALS = ("progress", "platform")
TASK_FOR_TERRAIN = {family: family for family in TERRAINS}   # config/tasks/<family>.yaml per terrain family


class TaskFileError(ValueError):
    """A task file with a missing, mistyped or unknown key (the message names file, key and allowed keys)."""


def sigmoid_reward(s: float, k: float, alpha: float, beta: float, gamma: float) -> float:
    """Eq. (reward_ge): k * (1 / (1 + exp(-alpha (s + beta))) - gamma), overflow-safe."""
    z = alpha * (s + beta)
    sig = 1.0 / (1.0 + math.exp(-z)) if z >= 0 else math.exp(z) / (1.0 + math.exp(z))
    return k * (sig - gamma)


@dataclass(frozen=True)
class SubReward:
    k: float
    alpha: float
    beta: float
    gamma: float

    def __call__(self, s: float) -> float:
        return sigmoid_reward(s, self.k, self.alpha, self.beta, self.gamma)


@dataclass(frozen=True)
class DriftLoss:
    """Eq. (penalty), L1 = -k' (|l_x| + delta)^alpha' + beta'."""
    k: float
    delta: float
    alpha: float
    beta: float

    def __call__(self, lateral_offset: float) -> float:
        return -self.k * (abs(lateral_offset) + self.delta) ** self.alpha + self.beta


@dataclass(frozen=True)
class RockingLoss:
    """L2 = -k * max(0, omega_d - onset)^2: a graded cost of the roll rate below omega_f, so a
    learner sees how close a stride came to a fall, not only the falls (docs/reward.md).

    The shape of every optional loss (docs/extending.md, "A reward term"): its constants are the
    dataclass fields (all floats, all required in its section), SIGNAL the StrideSignals field it
    is computed from, TERM its name in RewardTerms.losses and in `info` (reward_<TERM>), LIMITS
    the sign each constant must have, EXAMPLE valid constants, a signal value at which the loss is
    not zero and the loss there worked out by hand (the registry's round-trip test checks it)."""
    onset: float
    k: float
    SIGNAL: ClassVar[str] = "max_roll_rate"
    TERM: ClassVar[str] = "L2"
    LIMITS: ClassVar[dict] = {"onset": ("> 0", lambda v: v > 0), "k": (">= 0 (L2 is a loss)", lambda v: v >= 0)}
    EXAMPLE: ClassVar[tuple] = ({"onset": 4.0, "k": 0.5}, 5.5, -1.125)     # -0.5 (5.5 - 4)^2

    def __call__(self, max_roll_rate: float) -> float:
        excess = max_roll_rate - self.onset
        return -self.k * excess * excess if excess > 0.0 else 0.0


OPTIONAL_LOSSES["rocking"] = RockingLoss
BASE_TERMS = ("L0", "L1")              # the paper's losses: an optional loss's TERM must be another name


def section_schema(name: str) -> dict:
    """key -> (type, required) of a task file's section: SCHEMA's, or an optional loss's fields
    (read from the registry each time, so a loss registered later is a section at once)."""
    if name in OPTIONAL_LOSSES:
        return {f.name: (float, True) for f in fields(OPTIONAL_LOSSES[name])}
    return SCHEMA[name]


def top_keys() -> tuple:
    return ("name", "description", "gait", "sub_rewards", *SCHEMA, *OPTIONAL_LOSSES)


@dataclass
class StrideSignals:
    """Ground-truth quantities of one stride, as the reward needs them."""
    duration: float              # [s]
    forward_velocity: float      # [m/stride] along the intended path
    upward_velocity: float       # [m/stride]
    yaw_rate: float              # [rad/stride]
    heading_deviation: float     # theta_d [rad], >= 0
    lateral_offset: float        # l_x [m] at the end of the stride
    max_roll_rate: float         # max |omega_x| in the stride [rad/s]
    tilt: float                  # max(|roll|, |pitch|) at the end of the stride [rad]

    def as_info(self) -> dict:
        """Every signal by its name, for an env's `info` (duration is the env's stride_period,
        lateral_offset its judge's): a new signal shows there without another list to edit."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("duration", "lateral_offset")}


@dataclass
class RewardTerms:
    total: float
    fell: bool
    fall_penalty: float                         # P_f if fell else 0
    sub_rewards: dict = field(default_factory=dict)   # signal -> r(s) (required ones only)
    L0: float = 0.0
    L1: float = 0.0
    losses: dict = field(default_factory=dict)  # TERM -> value of the task's optional losses (L2: rocking)

    @property
    def L2(self) -> float:
        """The rocking loss (0 when the task has none)."""
        return self.losses.get("L2", 0.0)

    def as_info(self) -> dict:
        d = {"reward_total": self.total, "reward_fall": self.fall_penalty, "reward_L0": self.L0, "reward_L1": self.L1}
        for cls in OPTIONAL_LOSSES.values():         # every registered one, 0 when the task has none
            d[f"reward_{cls.TERM}"] = self.losses.get(cls.TERM, 0.0)
        for name in SIGNALS:
            d[f"reward_{name}"] = self.sub_rewards.get(name, 0.0)
        return d


def _check_number(path, where, value, kind):
    if kind is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif kind is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    else:
        ok = isinstance(value, kind)
    if not ok:
        raise TaskFileError(f"{path}: key '{where}' must be {kind.__name__}, got {value!r}")
    return kind(value)


def _section(path, raw, name):
    sec = raw.get(name)
    schema = section_schema(name)
    if sec is None and name in OPTIONAL_LOSSES:
        return None
    if sec is None:
        raise TaskFileError(f"{path}: missing section '{name}' (a mapping with keys {', '.join(schema)})")
    if not isinstance(sec, dict):
        raise TaskFileError(f"{path}: section '{name}' must be a mapping with keys {', '.join(schema)}, got {sec!r}")
    unknown = set(sec) - set(schema)
    if unknown:
        raise TaskFileError(f"{path}: unknown key '{name}.{sorted(unknown)[0]}'; "
                            f"allowed keys in '{name}': {', '.join(schema)}")
    out = {}
    for key, (kind, required) in schema.items():
        if key not in sec:
            if required:
                raise TaskFileError(f"{path}: missing key '{name}.{key}'; '{name}' needs {', '.join(schema)}")
            continue
        out[key] = _check_number(path, f"{name}.{key}", sec[key], kind)
    return out


@dataclass(frozen=True)
class RewardTask:
    name: str
    sub_rewards: dict            # signal -> SubReward (only the required axes)
    fall_roll_rate: float        # omega_f [rad/s]
    fall_tilt: float             # [rad]
    fall_penalty: float          # P_f
    heading_threshold: float     # theta_u [rad]
    heading_loss: float          # L0 value when exceeded (-1 in the paper)
    drift: DriftLoss             # L1
    success_progress: float      # [m]
    max_lateral_offset: float    # [m]
    max_strides: int
    goal: str                    # 'progress' (>= success_progress) or 'platform' (spiral top)
    gait: str = "trot"           # footfall pattern the decoder uses for this task (decoder.GAITS)
    losses: dict = field(default_factory=dict)   # section -> loss of the optional sections present (OPTIONAL_LOSSES)
    source: str = field(default="", compare=False)   # where it was read from (messages only)

    @property
    def rocking(self) -> "RockingLoss | None":
        """L2 (optional section 'rocking'), None when the task has none."""
        return self.losses.get("rocking")

    @staticmethod
    def load(path: str | Path) -> "RewardTask":
        p = Path(path)
        if not p.is_file() and p.parent == tasks_dir():
            raise TaskFileError(f"no task file {p}: a terrain family needs its config/tasks/<family>.yaml "
                                "and config/ppo/<family>.yaml (docs/extending.md)")
        try:
            raw = yaml.safe_load(p.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise TaskFileError(f"cannot read task file {p}: {exc}") from exc
        return RewardTask.from_mapping(raw, str(p))

    @staticmethod
    def from_mapping(raw, source: str) -> "RewardTask":
        """A task from its task-file mapping (a loaded YAML file, or the 'task' section of a
        training config.yaml); source names it in the error messages."""
        p = source
        keys = top_keys()
        if not isinstance(raw, dict):
            raise TaskFileError(f"{p}: expected a mapping with keys {', '.join(keys)}")
        unknown = set(raw) - set(keys)
        if unknown:
            raise TaskFileError(f"{p}: unknown key '{sorted(unknown)[0]}'; allowed keys: {', '.join(keys)}")
        name = raw.get("name")
        if not isinstance(name, str):
            raise TaskFileError(f"{p}: key 'name' must be a string, got {name!r}")
        gait = raw.get("gait")
        if gait not in GAIT_NAMES:
            raise TaskFileError(f"{p}: key 'gait' must be one of {', '.join(GAIT_NAMES)}, got {gait!r}")
        subs_raw = raw.get("sub_rewards")
        if not isinstance(subs_raw, dict) or not subs_raw:
            raise TaskFileError(f"{p}: missing section 'sub_rewards' (a mapping from one or more of "
                                f"{', '.join(SIGNALS)} to {{k, alpha, beta, gamma}})")
        subs = {}
        for sig, consts in subs_raw.items():
            if sig not in SIGNALS:
                raise TaskFileError(f"{p}: unknown key 'sub_rewards.{sig}'; "
                                    f"allowed keys in 'sub_rewards': {', '.join(SIGNALS)}")
            if not isinstance(consts, dict):
                raise TaskFileError(f"{p}: key 'sub_rewards.{sig}' must be a mapping with keys {', '.join(SUB_REWARD_KEYS)}")
            bad = set(consts) - set(SUB_REWARD_KEYS)
            if bad:
                raise TaskFileError(f"{p}: unknown key 'sub_rewards.{sig}.{sorted(bad)[0]}'; "
                                    f"allowed keys: {', '.join(SUB_REWARD_KEYS)}")
            vals = {}
            for key in SUB_REWARD_KEYS:
                if key not in consts:
                    raise TaskFileError(f"{p}: missing key 'sub_rewards.{sig}.{key}'; needs {', '.join(SUB_REWARD_KEYS)}")
                vals[key] = _check_number(p, f"sub_rewards.{sig}.{key}", consts[key], float)
            subs[sig] = SubReward(**vals)
        fall = _section(p, raw, "fall")
        heading = _section(p, raw, "heading")
        drift = _section(p, raw, "drift")
        episode = _section(p, raw, "episode")
        losses = {}
        for section, cls in OPTIONAL_LOSSES.items():
            consts = _section(p, raw, section)
            if consts is None:
                continue
            for key, (allowed, ok) in cls.LIMITS.items():
                if not ok(consts[key]):
                    raise TaskFileError(f"{p}: key '{section}.{key}' must be {allowed}, got {consts[key]}")
            losses[section] = cls(**consts)
        if episode["goal"] not in GOALS:
            raise TaskFileError(f"{p}: key 'episode.goal' must be one of {', '.join(GOALS)}, got {episode['goal']!r}")
        for where, v in (("fall.roll_rate", fall["roll_rate"]), ("fall.tilt", fall["tilt"]),
                         ("heading.threshold", heading["threshold"]),
                         ("episode.max_lateral_offset", episode["max_lateral_offset"]),
                         ("episode.max_strides", episode["max_strides"])):
            if not v > 0:
                raise TaskFileError(f"{p}: key '{where}' must be > 0, got {v}")
        # signs: a penalty or loss of the wrong sign rewards what it should punish; a negative
        # delta makes (|l_x| + delta)^alpha complex near the line (float() fails mid-training)
        signs = [("fall.penalty", fall["penalty"], "< 0 (a fall costs reward)", fall["penalty"] < 0),
                 ("heading.loss", heading["loss"], "<= 0 (a loss)", heading["loss"] <= 0),
                 ("drift.k", drift["k"], ">= 0 (L1 = -k (|l_x| + delta)^alpha + beta is a loss)", drift["k"] >= 0),
                 ("drift.delta", drift["delta"], ">= 0 (|l_x| + delta is raised to the power alpha)", drift["delta"] >= 0),
                 ("drift.alpha", drift["alpha"], "> 0 (the loss grows with the offset)", drift["alpha"] > 0)]
        for where, v, allowed, ok in signs:
            if not ok:
                raise TaskFileError(f"{p}: key '{where}' must be {allowed}, got {v}")
        return RewardTask(
            name=name, sub_rewards=subs,
            fall_roll_rate=fall["roll_rate"], fall_tilt=fall["tilt"], fall_penalty=fall["penalty"],
            heading_threshold=heading["threshold"], heading_loss=heading["loss"],
            drift=DriftLoss(**drift),
            success_progress=episode["success_progress"], max_lateral_offset=episode["max_lateral_offset"],
            max_strides=episode["max_strides"], goal=episode["goal"], gait=gait,
            losses=losses, source=source)

    @staticmethod
    def for_terrain(terrain_name: str) -> "RewardTask":
        """The task file of a terrain family (config/tasks/<family>.yaml)."""
        if terrain_name not in TASK_FOR_TERRAIN:
            raise TaskFileError(f"no task file for terrain {terrain_name!r}; known: {', '.join(TASK_FOR_TERRAIN)}")
        return RewardTask.load(tasks_dir() / f"{TASK_FOR_TERRAIN[terrain_name]}.yaml")

    @staticmethod
    def resolve(task, terrain_name: str) -> "RewardTask":
        """task: None (by terrain family), a RewardTask, a family's task name (TERRAINS) or a path;
        checked against the terrain: `goal: platform` needs a course that ends on one."""
        if task is None:
            resolved = RewardTask.for_terrain(terrain_name)
        elif isinstance(task, RewardTask):
            resolved = task
        elif str(task) in TASK_FOR_TERRAIN:
            resolved = RewardTask.for_terrain(str(task))
        else:
            resolved = RewardTask.load(task)
        if resolved.goal == "platform" and terrain_name not in FAMILIES_WITH_PLATFORM:
            raise TaskFileError(f"task {resolved.name!r} has episode.goal 'platform', but terrain family "
                                f"{terrain_name!r} has no top platform (only {', '.join(FAMILIES_WITH_PLATFORM)} "
                                "does); use goal: progress (success at episode.success_progress)")
        return resolved

    # -- the reward ----------------------------------------------------------------------
    def fell(self, s: StrideSignals) -> bool:
        return s.max_roll_rate > self.fall_roll_rate or s.tilt > self.fall_tilt

    def L0(self, s: StrideSignals) -> float:
        return self.heading_loss if s.heading_deviation > self.heading_threshold else 0.0

    def L1(self, s: StrideSignals) -> float:
        return self.drift(s.lateral_offset)

    def compute(self, s: StrideSignals) -> RewardTerms:
        if self.fell(s):
            return RewardTerms(total=self.fall_penalty, fell=True, fall_penalty=self.fall_penalty)
        subs = {name: r(getattr(s, name)) for name, r in self.sub_rewards.items()}
        l0, l1 = self.L0(s), self.L1(s)
        losses = {loss.TERM: loss(getattr(s, loss.SIGNAL)) for loss in self.losses.values()}
        return RewardTerms(total=sum(subs.values()) + l0 + l1 + sum(losses.values()), fell=False, fall_penalty=0.0,
                           sub_rewards=subs, L0=l0, L1=l1, losses=losses)

    def as_dict(self) -> dict:
        """The task's constants as a task-file mapping: from_mapping(as_dict()) == self (but
        for `source`). A training run writes it into its config.yaml ('task')."""
        out = {"name": self.name, "gait": self.gait,
               "sub_rewards": {k: dict(vars(v)) for k, v in self.sub_rewards.items()},
               "fall": {"roll_rate": self.fall_roll_rate, "tilt": self.fall_tilt, "penalty": self.fall_penalty},
               "heading": {"threshold": self.heading_threshold, "loss": self.heading_loss},
               "drift": dict(vars(self.drift)),
               "episode": {"success_progress": self.success_progress, "max_lateral_offset": self.max_lateral_offset,
                           "max_strides": self.max_strides, "goal": self.goal}}
        for section, loss in self.losses.items():
            out[section] = {f.name: getattr(loss, f.name) for f in fields(loss)}
        return out
