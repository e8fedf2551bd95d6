"""Foot-polar action decoder: gait clock + foot trajectories + leg IK -> 13 servo targets.

The paper's action (Section IV-A) per leg: rho (foot lift), theta (sweep half-amplitude,
i.e. step length) and f' (stride frequency); legs in the order LF, RF, LH, RH (the order
of nermo_msgs/FootPolarAction). The interpretation implemented here is written down in
docs/decoder.md. numpy only (no rclpy): decoder_node, the Gymnasium env, the tests and the
benchmarks all run this code.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from nermo_sim.kinematics import LegKinematics, standing_pose
from nermo_sim.robot import LEG_ORDER, RobotDescription, load_description
from nermo_sim.serial.protocol import HOST_TIMEOUT_S

from nermo_policy.paths import config_dir

CONTROL_DT = 0.01                       # [s] the robot's (and the sim's) 100 Hz control tick
ACTION_SIZE = 12                        # [rho x4, theta x4, frequency x4]
PARAMETERS = ("rho", "theta", "frequency")
#: Trot: the diagonal pairs LF+RH and RF+LH move together, the pairs half a stride apart.
TROT_PHASE_OFFSETS = np.array([0.0, math.pi, math.pi, 0.0])   # LF, RF, LH, RH


@dataclass(frozen=True)
class Gait:
    """A footfall pattern: when each leg starts its swing (fraction of the stride, legs in
    the order LF, RF, LH, RH) and the stance duty factor (fraction of the stride a foot is
    on the ground). A leg's phase is clock phase + offset; its stance is [0, 2 pi duty)."""
    name: str
    swing_start: tuple          # clock fraction at which each leg lifts off
    duty_factor: float
    spine_sway: float = 0.0     # [rad] lateral spine flexion spine_flex = A sin(clock phase + spine_phase)
    spine_phase: float = 0.0    # [rad]
    lift_profile: tuple | None = None   # (rise, fall) fractions of the swing; None = half sine (foot_polar)
    # [rad] fore-aft body surge: every foot's sweep centre psi0 - A sin(2 clock phase + surge_phase)
    surge: float = 0.0
    surge_phase: float = 0.0    # [rad]
    rho_limit: float | None = None     # [m] a lower lift limit than the table's in this gait (None: the table's)
    theta_limit: float | None = None   # [rad] a lower sweep limit than the table's less the surge (None: that)

    def surge_offset(self, phases) -> np.ndarray:
        """[rad] the shift of every leg's sweep centre at clock phases (0 without surge). Twice
        per stride, as the walk swings a hind and a front foot in turn: with A > 0 and phase 0 the
        feet are behind the hips (the body forward, towards the front feet) while a hind foot swings
        in the walk's order (clock fractions [0, 1/4) and [1/2, 3/4)), and ahead while a front one does."""
        phases = np.asarray(phases, dtype=float)
        if not self.surge:
            return np.zeros_like(phases)
        return -self.surge * np.sin(2.0 * phases + self.surge_phase)

    @property
    def phase_offsets(self) -> np.ndarray:
        return 2.0 * math.pi * np.mod(self.duty_factor - np.asarray(self.swing_start, float), 1.0)


#: The named gaits (docs/decoder.md). trot: the plain trot of the open-loop baseline
#: (duty 0.5, two feet on the ground at every instant, a knife edge on the support
#: diagonal). walk: the lateral-sequence walk of slow rodents and of small robots on
#: steps: LH, LF, RH, RF lift off a quarter stride apart and, with duty 0.75, three
#: feet are always on the ground (the body rests on a support triangle, so a swing foot
#: really leaves the ground instead of the body tipping onto it).
#: walk_sway: the walk with NeRmo's lateral spine flexion phase-locked to the gait clock,
#: which shifts the mass away from a swinging hind leg: 0.15 rad at phase +7/4 pi raised the
#: hind-foot clearance from 15 to 24 mm at 1.2 Hz, theta 0.5 (python -m nermo_policy.foot_lift
#: --sweep; docs/decoder.md "Limit: 15 mm steps"). Experimental: no task file uses it yet;
#: a run chooses it with the training config key 'gait'.
#: walk_step: the walk with a step-over swing: the foot is fully lifted after the first 40 %
#: of its swing, stays up while it moves forward and comes down in the last 15 %, so it is
#: still high where a riser stands (the half sine has lost most of its lift there). It is
#: the first shape with which one fixed action climbs the five 15 mm steps (docs/decoder.md,
#: "Limit: 15 mm steps"); the 15 mm stairs runs choose it (training config key 'gait').
#: walk_step_surge: walk_step with a fore-aft body surge twice per stride (Gait.surge_offset,
#: 0.08 rad at phase pi/2): every foot's sweep centre moves back and forth by ~4 mm under the
#: hips, so the body's mass is not left on the edge of the support triangle while a foot swings.
#: Open loop on 15 mm steps with the spiral's 10 cm treads it is the first fixed action that
#: climbs them (docs/decoder.md, "The body surge"). Chosen per run ('gait'); policies/stairs15's last stage.
#: walk_step_surge_early: walk_step_surge with the foot fully lifted after the first 25 % of its
#: swing instead of 40 %, so that it is up before it reaches a riser it would catch (spiral
#: candidate 28, results/spiral15_selection.md: candidate 27 put into it untrained climbs the
#: 5 mm spiral at 41.5 mm/stride against 39.8 in its own gait). Lifting early at the back of a
#: long sweep needs the hip beyond its limit, so its envelope is rho <= 25 mm, theta <= 0.88 rad
#: (the policies' range, 25 mm and 0.7 rad, lies inside). Experimental; chosen per run ('gait').
GAITS = {
    "trot": Gait("trot", (0.5, 0.0, 0.0, 0.5), 0.5),
    "walk": Gait("walk", (0.25, 0.75, 0.0, 0.5), 0.75),
    "walk_sway": Gait("walk_sway", (0.25, 0.75, 0.0, 0.5), 0.75, spine_sway=0.15, spine_phase=1.75 * math.pi),
    "walk_step": Gait("walk_step", (0.25, 0.75, 0.0, 0.5), 0.75, lift_profile=(0.4, 0.15)),
    "walk_step_surge": Gait("walk_step_surge", (0.25, 0.75, 0.0, 0.5), 0.75, lift_profile=(0.4, 0.15),
                            surge=0.08, surge_phase=0.5 * math.pi),
    "walk_step_surge_early": Gait("walk_step_surge_early", (0.25, 0.75, 0.0, 0.5), 0.75, lift_profile=(0.25, 0.15),
                                  surge=0.08, surge_phase=0.5 * math.pi, rho_limit=0.025, theta_limit=0.88),
}
#: The gait of the no-learning baseline OPEN_LOOP_TROT (Decoder(gait=BASELINE_GAIT)).
BASELINE_GAIT = "trot"


def gait_variant(base: str, duty: float | None = None, spine_sway: float | None = None,
                 spine_phase: float | None = None, lift_profile: tuple | None = None,
                 surge: float | None = None, surge_phase: float | None = None) -> Gait:
    """The named gait `base` with some of its parameters changed (None = the base's), for
    measurements such as `open_loop_sweep --duty/--sway/--lift-rise`; the footfall order stays
    the base's. Its name lists what changed, e.g. 'walk_step[duty=0.85]'. A policy runs only
    with the named GAITS (a run's config.yaml records a name)."""
    if base not in GAITS:
        raise ValueError(f"gait must be one of {sorted(GAITS)}, got {base!r}")
    g = GAITS[base]
    changes = []
    if duty is not None:
        if not (math.isfinite(duty) and 0.0 < duty < 1.0):
            raise ValueError(f"duty (the stance fraction of the stride) must lie strictly between 0 and 1, got {duty!r}")
        g = dataclasses.replace(g, duty_factor=float(duty))
        changes.append(f"duty={duty:g}")
    if spine_sway is not None or spine_phase is not None:
        amp = g.spine_sway if spine_sway is None else spine_sway
        phase = g.spine_phase if spine_phase is None else spine_phase
        if not (math.isfinite(amp) and amp >= 0.0 and math.isfinite(phase)):
            raise ValueError(f"spine sway needs an amplitude >= 0 rad and a finite phase [rad], got {amp!r}, {phase!r}")
        g = dataclasses.replace(g, spine_sway=float(amp), spine_phase=float(phase))
        changes.append(f"sway={amp:g}@{phase:.3g}")
    if lift_profile is not None:
        rise, fall = (float(v) for v in lift_profile)
        if not (0.0 < rise and 0.0 < fall and rise + fall <= 1.0):
            raise ValueError("a lift profile (rise, fall) needs fractions of the swing > 0 with rise + fall <= 1, "
                             f"got ({rise:g}, {fall:g})")
        g = dataclasses.replace(g, lift_profile=(rise, fall))
        changes.append(f"lift={rise:g}/{fall:g}")
    if surge is not None or surge_phase is not None:
        amp = g.surge if surge is None else surge
        phase = g.surge_phase if surge_phase is None else surge_phase
        if not (math.isfinite(amp) and amp >= 0.0 and math.isfinite(phase)):
            raise ValueError(f"a body surge needs an amplitude >= 0 rad and a finite phase [rad], got {amp!r}, {phase!r}")
        g = dataclasses.replace(g, surge=float(amp), surge_phase=float(phase))
        changes.append(f"surge={amp:g}@{phase:.3g}")
    return dataclasses.replace(g, name=f"{base}[{','.join(changes)}]") if changes else g


class ActionBoundsError(ValueError):
    """The action bounds file is missing a key or holds a bad value."""


@dataclass(frozen=True)
class PolarAction:
    """One stride's action in physical units; arrays of 4 in the leg order LF, RF, LH, RH."""
    rho: np.ndarray          # [m]
    theta: np.ndarray        # [rad]
    frequency: np.ndarray    # [Hz]

    @staticmethod
    def uniform(rho: float, theta: float, frequency: float) -> "PolarAction":
        return PolarAction(np.full(4, float(rho)), np.full(4, float(theta)), np.full(4, float(frequency)))

    @staticmethod
    def from_vector(v) -> "PolarAction":
        v = np.asarray(v, dtype=float).reshape(ACTION_SIZE)
        return PolarAction(v[0:4].copy(), v[4:8].copy(), v[8:12].copy())

    def as_vector(self) -> np.ndarray:
        return np.concatenate([np.asarray(self.rho, float), np.asarray(self.theta, float),
                               np.asarray(self.frequency, float)])

    @property
    def stride_frequency(self) -> float:
        """The one frequency the gait clock runs at: the mean of the legs' f' (docs/decoder.md)."""
        return float(np.mean(self.frequency))


#: The no-learning baseline: a hand-made open-loop trot, the same for every leg.
OPEN_LOOP_TROT = PolarAction.uniform(rho=0.015, theta=0.5, frequency=1.25)
#: Zero lift and zero sweep: every foot stays under its hip at the neutral radius, i.e.
#: exactly nermo_sim.kinematics.standing_pose(); the clock keeps running at the baseline rate.
STAND = PolarAction.uniform(rho=0.0, theta=0.0, frequency=OPEN_LOOP_TROT.stride_frequency)


@dataclass(frozen=True)
class ActionBounds:
    """The action bounds table (config/action_bounds.yaml) and the affine map between the
    physical action and the policy's normalised action in [-1, 1]^12.

    low/high: the policy's action range (what -1 and +1 mean): the table's, or a run's own
    range within the limits (training config 'action_bounds', `with_range`).
    limit_low/limit_high: the physical envelope the decoder clips every action to (the
    table's 'limits'; a parameter without one is limited to its range)."""
    low: np.ndarray              # (12,)
    high: np.ndarray             # (12,)
    neutral_angle: float = 0.0
    source: str = ""
    limit_low: np.ndarray | None = None     # (12,); None = low
    limit_high: np.ndarray | None = None    # (12,); None = high

    def __post_init__(self):
        if self.limit_low is None:
            object.__setattr__(self, "limit_low", np.array(self.low, dtype=float))
        if self.limit_high is None:
            object.__setattr__(self, "limit_high", np.array(self.high, dtype=float))

    @staticmethod
    def _pair(p, key: str, entry) -> tuple[float, float]:
        if not isinstance(entry, dict) or set(entry) != {"low", "high"}:
            raise ActionBoundsError(f"{p}: key '{key}' must be a mapping {{low: NUMBER, high: NUMBER}}, got {entry!r}")
        lo, hi = entry["low"], entry["high"]
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (lo, hi)) or not lo < hi:
            raise ActionBoundsError(f"{p}: '{key}' needs numbers with low < high, got low={lo!r} high={hi!r}")
        return float(lo), float(hi)

    @staticmethod
    def load(path: str | Path | None = None) -> "ActionBounds":
        p = Path(path) if path else config_dir() / "action_bounds.yaml"
        try:
            raw = yaml.safe_load(p.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise ActionBoundsError(f"cannot read action bounds {p}: {exc}") from exc
        allowed = set(PARAMETERS) | {"neutral_angle", "limits"}
        if not isinstance(raw, dict):
            raise ActionBoundsError(f"{p}: expected a mapping with keys {sorted(allowed)}")
        unknown = set(raw) - allowed
        if unknown:
            raise ActionBoundsError(f"{p}: unknown key(s) {sorted(unknown)}; allowed keys: {sorted(allowed)}")
        limits = raw.get("limits") or {}
        if not isinstance(limits, dict) or set(limits) - set(PARAMETERS):
            raise ActionBoundsError(f"{p}: 'limits' must map some of {list(PARAMETERS)} to {{low, high}}, got {limits!r}")
        low, high, lim_low, lim_high = [], [], [], []
        for name in PARAMETERS:
            lo, hi = ActionBounds._pair(p, name, raw.get(name))
            llo, lhi = ActionBounds._pair(p, f"limits.{name}", limits[name]) if name in limits else (lo, hi)
            if llo > lo or lhi < hi:
                raise ActionBoundsError(f"{p}: 'limits.{name}' [{llo}, {lhi}] must contain the range [{lo}, {hi}]")
            low += [lo] * 4
            high += [hi] * 4
            lim_low += [llo] * 4
            lim_high += [lhi] * 4
        neutral = raw.get("neutral_angle", 0.0)
        if not isinstance(neutral, (int, float)) or isinstance(neutral, bool):
            raise ActionBoundsError(f"{p}: 'neutral_angle' must be a number [rad], got {neutral!r}")
        if lim_low[8] <= 0.0:
            raise ActionBoundsError(f"{p}: frequency.low must be > 0 Hz, got {lim_low[8]}")
        return ActionBounds(np.array(low), np.array(high), float(neutral), str(p), np.array(lim_low), np.array(lim_high))

    def with_range(self, ranges: dict | None, source: str = "action_bounds") -> "ActionBounds":
        """These bounds with a run's own action range: {parameter: {low, high}} for some of
        rho/theta/frequency (None or {} = unchanged), each inside the limits. The limits stay."""
        if not ranges:
            return self
        if not isinstance(ranges, dict) or set(ranges) - set(PARAMETERS):
            raise ActionBoundsError(f"{source}: must map some of {list(PARAMETERS)} to {{low: NUMBER, high: NUMBER}}, "
                                    f"got {ranges!r}")
        low, high = self.low.copy(), self.high.copy()
        for name, entry in ranges.items():
            k = PARAMETERS.index(name)
            lo, hi = ActionBounds._pair(source, name, entry)
            llo, lhi = self.limit_low[4 * k], self.limit_high[4 * k]
            if lo < llo or hi > lhi:
                raise ActionBoundsError(f"{source}: '{name}' [{lo:g}, {hi:g}] is outside the limits [{llo:g}, {lhi:g}] "
                                        f"of {self.source or 'config/action_bounds.yaml'}")
            low[4 * k:4 * k + 4], high[4 * k:4 * k + 4] = lo, hi
        return dataclasses.replace(self, low=low, high=high)

    @staticmethod
    def of(spec: "ActionBounds | dict | None", source: str = "action_bounds") -> "ActionBounds":
        """The bounds an env maps its actions with: an ActionBounds as it is, else the table's
        (load) with the range `spec` ({parameter: {low, high}}; None = the table's range)."""
        return spec if isinstance(spec, ActionBounds) else ActionBounds.load().with_range(spec, source)

    def ranges(self) -> dict:
        """The range as config.yaml records it: {rho, theta, frequency: {low, high}}."""
        return {name: {"low": float(self.low[4 * k]), "high": float(self.high[4 * k])}
                for k, name in enumerate(PARAMETERS)}

    def same_range(self, other: "ActionBounds") -> bool:
        """Do both map the normalised action to the same physical one?"""
        return bool(np.array_equal(self.low, other.low) and np.array_equal(self.high, other.high))

    # -- the one affine map, both ways -------------------------------------------------
    def to_physical(self, normalised) -> np.ndarray:
        """[-1, 1]^12 -> physical (12,) (values outside [-1, 1] are clipped first)."""
        a = np.clip(np.asarray(normalised, dtype=float).reshape(ACTION_SIZE), -1.0, 1.0)
        return self.low + (a + 1.0) * 0.5 * (self.high - self.low)

    def to_normalised(self, physical) -> np.ndarray:
        """physical (12,) -> [-1, 1]^12 (the exact inverse of to_physical inside the bounds)."""
        p = np.asarray(physical, dtype=float).reshape(ACTION_SIZE)
        return 2.0 * (p - self.low) / (self.high - self.low) - 1.0

    def clip(self, physical) -> tuple[np.ndarray, int]:
        """Clip a physical action into the limits (the envelope, not the policy's range);
        returns (clipped, number of values clipped)."""
        p = np.asarray(physical, dtype=float).reshape(ACTION_SIZE)
        c = np.clip(p, self.limit_low, self.limit_high)
        return c, int(np.count_nonzero(c != p))


def swing_lift(s, profile: tuple | None = None):
    """Fraction of the lift rho at swing progress s in [0, 1]. None: the half sine sin(pi s).
    (rise, fall): a quarter sine up over the first `rise` of the swing, 1 in between, a quarter
    cosine down over the last `fall` (a step-over swing: full height until late in the swing)."""
    s = np.asarray(s, dtype=float)
    if profile is None:
        return np.sin(math.pi * s)
    rise, fall = profile
    up = np.sin(0.5 * math.pi * np.clip(s / rise, 0.0, 1.0))
    down = np.cos(0.5 * math.pi * np.clip((s - (1.0 - fall)) / fall, 0.0, 1.0))
    return np.minimum(up, down)


def foot_polar(phase, rho, theta, r0: float, psi0: float = 0.0, duty: float = 0.5, lift_profile: tuple | None = None):
    """Foot position (r, psi) of legs at their own stride phase in [0, 2 pi).

    With b = 2 pi duty the stance part of the stride (duty 0.5: b = pi):
    stance [0, b), s = phase / b: psi goes linearly from psi0 + theta to psi0 - theta at
                   r = r0 (the foot moves backwards under the hip, so the body moves forwards);
    swing [b, 2 pi), s = (phase - b) / (2 pi - b): psi returns as a half cosine from
                   psi0 - theta to psi0 + theta while r = r0 - rho sin(pi s) (the foot lifts
                   by up to rho at mid-swing); with a lift_profile r = r0 - rho swing_lift(s, profile).
    Vectorised over legs (all arguments broadcast).
    """
    phase = np.mod(np.asarray(phase, dtype=float), 2.0 * math.pi)
    rho = np.asarray(rho, dtype=float)
    theta = np.asarray(theta, dtype=float)
    b = 2.0 * math.pi * float(duty)
    stance = phase < b
    s_stance = phase / b
    s_swing = np.clip((phase - b) / (2.0 * math.pi - b), 0.0, 1.0)
    psi = np.where(stance, theta * (1.0 - 2.0 * s_stance), -theta * np.cos(math.pi * s_swing)) + psi0
    r = np.where(stance, r0, r0 - rho * swing_lift(s_swing, lift_profile))
    return r, psi


def resolve_gait(gait: "str | Gait | None") -> Gait:
    """A Gait as it is (a measured variant, gait_variant), a name of GAITS, or None = BASELINE_GAIT.
    ValueError for an unknown name."""
    if isinstance(gait, Gait):
        return gait
    name = BASELINE_GAIT if gait is None else gait
    if name not in GAITS:
        raise ValueError(f"gait must be one of {sorted(GAITS)}, got {name!r}")
    return GAITS[name]


def limits_in_gait(bounds: ActionBounds, gait: Gait) -> ActionBounds:
    """`bounds` with the limits a gait leaves: the limits bound the foot's angle from the hip's
    neutral line (checked against the joint limits for the gaits without surge); a body surge moves
    the sweep centre by up to gait.surge, so theta's limit is that much lower in such a gait; a gait
    may lower the lift and sweep limits further (Gait.rho_limit, theta_limit: an early lift)."""
    if not (gait.surge or gait.rho_limit is not None or gait.theta_limit is not None):
        return bounds
    high = bounds.limit_high.copy()
    high[4:8] = high[4:8] - gait.surge
    if gait.theta_limit is not None:
        high[4:8] = np.minimum(high[4:8], gait.theta_limit)
    if gait.rho_limit is not None:
        high[0:4] = np.minimum(high[0:4], gait.rho_limit)
    return dataclasses.replace(bounds, limit_high=high)


# a clock that advanced by up to this many ticks at once is caught up tick by tick: up to the robot's
# own host timeout (after it the firmware has stood the robot up anyway, and a longer gap is an outage)
MAX_CATCH_UP_TICKS = round(HOST_TIMEOUT_S / CONTROL_DT)     # 50


def ticks_due(grid_ns: int | None, now_ns: int, dt: float = CONTROL_DT,
              most: int = MAX_CATCH_UP_TICKS) -> tuple[int, int, str]:
    """How many control ticks a timer callback at clock time `now_ns` stands for: (ticks, the
    tick grid's new time, what happened: "", "burst", "gap" or "back").

    A ROS timer on /clock runs its callback once however far the clock moved since: /clock that
    comes in bursts (a serial link's reads, a USB adapter's latency timer) skipped ticks and
    stretched the strides. So the ticks are counted on a grid of `dt` that follows the clock:
    every grid point passed is a tick (a late callback is followed by one with 0 due, so a
    jittery wall clock still gives one tick per `dt`). One tick, and the grid restarts at `now_ns`,
    for the first callback, a clock that went back (the decoder restarts the stride) and a jump
    of more than `most` ticks (a paused clock or a link outage is not replayed as strides)."""
    dt_ns = dt * 1e9
    if grid_ns is None:
        return 1, now_ns, ""
    n = math.floor((now_ns - grid_ns) / dt_ns + 0.5)
    if n < 0:
        return 1, now_ns, "back"
    if n > most:
        return 1, now_ns, "gap"
    return n, grid_ns + round(n * dt_ns), "burst" if n > 1 else ""


class GaitClock:
    """The one clock of the gait: owns the stride boundaries.

    The stride period is T = 1/f rounded to a whole number of control ticks (so every
    stride starts exactly on a tick and perception's windows align with the IMU samples).
    The frequency is fixed during a stride: set_frequency() takes effect at the next
    boundary. The phase is 2 pi * k / n at the k-th tick of an n-tick stride, so it is
    continuous across a boundary (2 pi == 0) whatever the new frequency.
    """

    def __init__(self, frequency: float, dt: float = CONTROL_DT):
        self.dt = float(dt)
        self._pending_frequency = float(frequency)
        self.stride_index = -1          # no stride has started before the first tick
        self.ticks_per_stride = 0
        self.tick_in_stride = 0
        self.stride_start = math.nan
        self.previous_start = math.nan

    def set_frequency(self, frequency: float) -> None:
        if not (math.isfinite(frequency) and frequency > 0.0):
            raise ValueError(f"stride frequency must be finite and > 0 Hz, got {frequency}")
        self._pending_frequency = float(frequency)

    @property
    def frequency(self) -> float:
        """The frequency of the stride in progress (effective, after rounding to ticks)."""
        return 1.0 / self.period if self.ticks_per_stride else self._pending_frequency

    @property
    def period(self) -> float:
        return self.ticks_per_stride * self.dt

    @property
    def phase(self) -> float:
        """Phase of the current tick, in [0, 2 pi)."""
        return 2.0 * math.pi * self.tick_in_stride / self.ticks_per_stride if self.ticks_per_stride else 0.0

    def ticks_for(self, frequency: float) -> int:
        return max(2, int(round(1.0 / (frequency * self.dt))))

    def restart(self) -> None:
        """End the stride in progress now: the next tick starts a new one (the index goes on) whose
        previous start is unknown (NaN), so no window is cut across a jump in time."""
        self.ticks_per_stride = 0
        self.tick_in_stride = 0
        self.stride_start = math.nan

    def tick(self, now: float) -> bool:
        """Advance to the next control tick at time `now`; True if a new stride starts at it."""
        if self.ticks_per_stride and self.tick_in_stride + 1 < self.ticks_per_stride:
            self.tick_in_stride += 1
            return False
        self.stride_index += 1
        self.tick_in_stride = 0
        self.ticks_per_stride = self.ticks_for(self._pending_frequency)
        self.previous_start = self.stride_start
        self.stride_start = float(now)
        return True


@dataclass
class StrideInfo:
    """What decoder_node publishes as nermo_msgs/StrideEvent at a boundary."""
    stride_index: int
    start: float               # [s] start of the new stride
    period: float              # [s] planned duration of the new stride
    previous_start: float      # [s] start of the stride that just ended (NaN for stride 0)
    action: PolarAction        # the action in force at the boundary


@dataclass
class DecoderTick:
    targets: np.ndarray                   # (13,) servo targets in robot.yaml joint order [rad]
    stride: StrideInfo | None = None      # set when a new stride starts at this tick
    standing: bool = False
    clipped_joints: int = 0               # joint targets clipped at this tick


@dataclass
class DecoderCounters:
    actions_received: int = 0
    actions_rejected: int = 0             # non-finite values: the whole action is dropped
    action_values_clipped: int = 0        # values outside the bounds (clipped, action kept)
    joint_targets_clipped: int = 0        # joint targets clipped to the servo limits
    timeouts: int = 0                     # times the robot was brought to the standing pose
    clock_jumps_back: int = 0             # ticks whose time was before the last one's (a new stride started)


class Decoder:
    """Gait clock + footfall pattern (`gait`: a name of GAITS or a Gait; default BASELINE_GAIT,
    the baseline's; the env and decoder_node pass the task's or the policy's training gait)
    + foot trajectories + IK. One instance per robot.

    submit() hands in a new action; it takes effect at the next tick() (the real robot's
    one-tick delay): rho and theta from that tick on, the frequency at the next stride
    boundary (the frequency is fixed within a stride). If no action arrives during
    `keep_walking_strides` strides the decoder keeps walking on the last one (and says so
    in `stale`); after `stand_after_strides` it commands the standing pose until an action
    comes. start_mode 'stand' stands until the first action, 'open_loop' walks
    OPEN_LOOP_TROT until the first action (and never times out before it).
    """

    START_MODES = ("stand", "open_loop")

    def __init__(self, description: RobotDescription | None = None, bounds: ActionBounds | None = None,
                 start_mode: str = "stand", dt: float = CONTROL_DT,
                 keep_walking_strides: int = 2, stand_after_strides: int = 4, gait: str | Gait | None = None):
        if start_mode not in self.START_MODES:
            raise ValueError(f"start_mode must be one of {self.START_MODES}, got {start_mode!r}")
        self.bounds = bounds or ActionBounds.load()
        self.gait = resolve_gait(gait)
        # what every action is clipped to: the limits, less a body surge's share of theta
        self.limits = limits_in_gait(self.bounds, self.gait)
        if np.any(self.bounds.high[4:8] > self.limits.limit_high[4:8] + 1e-12):
            why = (f"moves the sweep centre by up to {self.gait.surge:g} rad" if self.gait.theta_limit is None
                   else "limits the sweep (Gait.theta_limit)")
            raise ActionBoundsError(f"gait {self.gait.name!r} {why}, so theta may reach {self.limits.limit_high[4]:g} rad "
                                    f"in it; the action range asks for {self.bounds.high[4]:g}")
        if np.any(self.bounds.high[0:4] > self.limits.limit_high[0:4] + 1e-12):
            raise ActionBoundsError(f"gait {self.gait.name!r} limits the lift (Gait.rho_limit), so rho may "
                                    f"reach {self.limits.limit_high[0]:g} m in it; the action range asks for "
                                    f"{self.bounds.high[0]:g}")
        self.phase_offsets = self.gait.phase_offsets
        self.description = description or load_description()
        self.kin = LegKinematics(self.description)
        self.r0 = float(self.description.leg.neutral_radius)
        self.joint_names = self.description.joint_names
        self.hip_idx = np.array([self.joint_names.index(self.description.leg_joints(leg)[0]) for leg in LEG_ORDER])
        self.knee_idx = np.array([self.joint_names.index(self.description.leg_joints(leg)[1]) for leg in LEG_ORDER])
        self.spine_idx = self.joint_names.index("spine_flex")
        self.lower = np.array([j.lower for j in self.description.joints])
        self.upper = np.array([j.upper for j in self.description.joints])
        pose = standing_pose(self.description)
        self.standing_targets = np.array([pose[n] for n in self.joint_names])
        self.start_mode = start_mode
        self.keep_walking_strides = int(keep_walking_strides)
        self.stand_after_strides = int(stand_after_strides)
        self.counters = DecoderCounters()
        self.dt = float(dt)
        self.reset()

    def reset(self) -> None:
        """Back to the start mode and stride -1 (the next tick starts stride 0); counters are kept."""
        first = OPEN_LOOP_TROT if self.start_mode == "open_loop" else STAND
        self.action = first                      # in force now (rho/theta)
        self._action_version = 0
        self._table_key = None
        self._pending: PolarAction | None = None
        self.clock = GaitClock(first.stride_frequency, self.dt)
        self._last_now = math.nan                # the time of the last tick
        self.have_action = False                 # an action has arrived since reset
        self._arrived_this_stride = False
        self.strides_without_action = 0
        self.standing = self.start_mode == "stand"
        self.stale = False
        self.timed_out = False

    # -- input ---------------------------------------------------------------------------
    def submit(self, action: PolarAction | np.ndarray) -> bool:
        """A new physical action (PolarAction or (12,) array). Non-finite -> rejected
        (counted, False); out-of-bounds values -> clipped (counted). Latest one wins."""
        vec = action.as_vector() if isinstance(action, PolarAction) else np.asarray(action, dtype=float).reshape(-1)
        self.counters.actions_received += 1
        if vec.shape != (ACTION_SIZE,) or not np.all(np.isfinite(vec)):
            self.counters.actions_rejected += 1
            return False
        clipped, n = self.limits.clip(vec)
        self.counters.action_values_clipped += n
        self._pending = PolarAction.from_vector(clipped)
        return True

    def submit_normalised(self, normalised) -> bool:
        a = np.asarray(normalised, dtype=float).reshape(-1)
        if a.shape != (ACTION_SIZE,) or not np.all(np.isfinite(a)):
            self.counters.actions_received += 1
            self.counters.actions_rejected += 1
            return False
        return self.submit(self.bounds.to_physical(a))

    # -- output --------------------------------------------------------------------------
    def targets_at(self, phase: float, action: PolarAction) -> tuple[np.ndarray, int]:
        """13 servo targets for the clock phase `phase` under `action`; (targets, n clipped)."""
        q, clips = self._targets_for(np.array([float(phase)]), action)
        return q[0], int(clips[0])

    def stride_table(self, ticks: int, action: PolarAction) -> tuple[np.ndarray, np.ndarray]:
        """targets_at() for every tick of a `ticks`-tick stride at once: ((ticks, 13), clips per tick)."""
        return self._targets_for(2.0 * math.pi * np.arange(ticks) / ticks, action)   # phases as GaitClock.phase

    def foot_paths(self, phases: np.ndarray, action: PolarAction) -> tuple[np.ndarray, np.ndarray]:
        """The commanded foot positions (r, psi) of the four legs at clock phases (n,): ((n, 4), (n, 4)),
        in this gait (its footfall offsets, lift profile and body surge)."""
        phases = np.asarray(phases, dtype=float)
        psi0 = self.bounds.neutral_angle + self.gait.surge_offset(phases)[:, None]
        return foot_polar(phases[:, None] + self.phase_offsets[None, :], action.rho, action.theta, self.r0,
                          psi0, self.gait.duty_factor, self.gait.lift_profile)

    def _targets_for(self, phases: np.ndarray, action: PolarAction) -> tuple[np.ndarray, np.ndarray]:
        """Foot paths -> IK -> clipped targets at clock phases (n,): ((n, 13), clips per row)."""
        r, psi = self.foot_paths(phases, action)
        q1, q2 = self.kin.inverse(r, psi)
        q = np.tile(self.standing_targets, (phases.size, 1))
        q[:, self.hip_idx] = q1
        q[:, self.knee_idx] = q2
        if self.gait.spine_sway:
            q[:, self.spine_idx] = self.gait.spine_sway * np.sin(phases + self.gait.spine_phase)
        c = np.clip(q, self.lower, self.upper)
        return c, np.count_nonzero(c != q, axis=1)

    def _stride_table(self) -> tuple[np.ndarray, np.ndarray]:
        # the targets of a whole stride are computed once per (action, stride length):
        # the per-tick cost is then a row lookup (the env runs ~5000 ticks/s)
        key = (self._action_version, self.clock.ticks_per_stride)
        if key != self._table_key:
            self._table, self._table_clips = self.stride_table(self.clock.ticks_per_stride, self.action)
            self._table_key = key
        return self._table, self._table_clips

    def _targets(self) -> tuple[np.ndarray, int]:
        table, clips = self._stride_table()
        k = self.clock.tick_in_stride
        return table[k].copy(), int(clips[k])

    def ticks_to_boundary(self) -> int:
        """How many tick() calls will return before the next one starts a stride (0: the next
        tick is a boundary). A submitted action never moves the boundary: its frequency
        waits for it (GaitClock). Between boundaries tick() does not read `now`."""
        c = self.clock
        return c.ticks_per_stride - c.tick_in_stride - 1 if c.ticks_per_stride else 0

    def ticks_ahead(self, n: int) -> np.ndarray:
        """The servo targets of the next `n` ticks at once, (n, 13): exactly what n tick(nan) calls
        would return, when none of them can start a stride (n <= ticks_to_boundary()) and no action
        is pending (ValueError otherwise). Such ticks read no time and change nothing but the
        clock's tick and the clip counter, so they are one slice of the stride's table: the env
        steps a stride's physics in one block and gets its targets this way (~1 ms a stride less
        than 80 tick() calls)."""
        c = self.clock
        if self._pending is not None or not 0 <= n <= self.ticks_to_boundary():
            raise ValueError(f"ticks_ahead({n}): only ticks before the next boundary ({self.ticks_to_boundary()}) "
                             "with no action pending")
        self._last_now = math.nan
        k = c.tick_in_stride + 1
        c.tick_in_stride += n
        if self.standing:
            return np.tile(self.standing_targets, (n, 1))
        table, clips = self._stride_table()
        self.counters.joint_targets_clipped += int(clips[k:k + n].sum())
        return table[k:k + n].copy()

    def tick(self, now: float) -> DecoderTick:
        """One control tick at time `now` [s]: apply a pending action, advance the clock,
        return the servo targets (and the StrideInfo when a stride starts)."""
        if self._pending is not None:
            self.action = self._pending
            self._pending = None
            self._action_version += 1
            self.clock.set_frequency(self.action.stride_frequency)
            self.have_action = True
            self._arrived_this_stride = True
            self.standing = False
            self.stale = False
            self.timed_out = False
            self.strides_without_action = 0
        jumped = now < self._last_now   # time jumped back (a simulation reset under ROS time):
        if jumped:                      # no stride spans the jump
            self.counters.clock_jumps_back += 1
            self.clock.restart()
        self._last_now = now            # (NaN, as the env's ticks between boundaries give, compares False)
        new_stride = self.clock.tick(now)
        info = None
        if new_stride:
            # the cut stride is not counted as one without an action: the watchdog keeps its pace
            if self.clock.stride_index > 0 and self.have_action and not jumped:
                self.strides_without_action = 0 if self._arrived_this_stride else self.strides_without_action + 1
                self.stale = self.strides_without_action >= self.keep_walking_strides
                if self.strides_without_action >= self.stand_after_strides and not self.standing:
                    self.standing = True
                    self.timed_out = True
                    self.counters.timeouts += 1
            self._arrived_this_stride = False
            in_force = self.action
            if self.standing:
                in_force = PolarAction(np.zeros(4), np.zeros(4), np.full(4, self.clock.frequency))
            info = StrideInfo(self.clock.stride_index, self.clock.stride_start, self.clock.period,
                              self.clock.previous_start, in_force)
        if self.standing:
            return DecoderTick(self.standing_targets.copy(), info, True, 0)
        q, n = self._targets()
        self.counters.joint_targets_clipped += n
        return DecoderTick(q, info, False, n)
