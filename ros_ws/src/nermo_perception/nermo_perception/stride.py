"""The policy's IMU state for one gait stride (paper eq. obs): Env vectors of four IMU
channels over the window [t_start, t_end), from timestamped samples. No ROS import.

Axis mapping (the one place it is written in code; docs/perception.md repeats it).
The paper uses y as the forward axis; the project uses REP 103 (x forward, y left,
z up) and REP 145 for the IMU:

    state slot   project channel   paper name   meaning
    0..6         gyro_x            gyro_y       roll rate about the forward axis [rad/s]
    7..13        gyro_y            gyro_x       pitch rate about the left axis  [rad/s]
    14..20       gyro_z            gyro_z       yaw rate about the up axis      [rad/s]
    21..27       accel_x           acc_y        forward specific force          [m/s^2]

Windowing. The samples are placed by their stamps onto the nominal grid
t_start + n / rate_hz, n = 0..M-1, M = ceil((t_end - t_start) * rate_hz): each
channel is linearly interpolated in time at the grid points (np.interp on the
samples' own stamps). A dropped sample is thus replaced by the straight line between
its neighbours and a late (out-of-order) sample still lands at its own time, so
neither shifts the spectrum; grid points before the first / after the last sample
hold the edge value. The window is invalid (reason 'gap') when the longest stretch
without a sample -- between consecutive samples, or from t_start to the first
sample, or from the last sample to the last grid point -- exceeds max_gap_s
(default 0.035 s: up to 2 consecutive dropped samples at 100 Hz are filled, 3 are not).

Validity, in the order checked (the first failing reason is reported):
'bad_window' (t_end <= t_start, a stamp not finite, or a span too long to count), 'too_short' (M < min_samples),
'no_samples', 'gap', 'non_finite' (NaN/Inf in a used channel), 'saturated'
(|value| >= full scale * (1 - saturation_tolerance) on a used channel: gyro_x/y/z,
accel_x; the unused accel_y/z may clip on impacts without invalidating the state).
An invalid window gives vector = zeros, per_channel = zeros; never an exception.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from nermo_perception.spectral import DEFAULT_BAND, ENV_SIZE, env_vectors

# (project channel name, source array, axis index, paper's name)
STATE_CHANNELS = (
    ("gyro_x", "gyro", 0, "gyro_y"),
    ("gyro_y", "gyro", 1, "gyro_x"),
    ("gyro_z", "gyro", 2, "gyro_z"),
    ("accel_x", "accel", 0, "acc_y"),
)
CHANNEL_NAMES = tuple(c[0] for c in STATE_CHANNELS)
PAPER_NAMES = {c[0]: c[3] for c in STATE_CHANNELS}
STATE_SIZE = ENV_SIZE * len(STATE_CHANNELS)   # 28

GYRO_FULL_SCALE = math.radians(250.0)   # [rad/s] MPU-6050 +-250 deg/s range
ACCEL_FULL_SCALE = 2.0 * 9.80665        # [m/s^2] MPU-6050 +-2 g range

INVALID_REASONS = ("bad_window", "too_short", "no_samples", "gap", "non_finite", "saturated")


@dataclass(frozen=True)
class FeatureConfig:
    """Every constant of the stride features (the node exposes each as a parameter)."""
    rate_hz: float = 100.0
    band: tuple = DEFAULT_BAND
    min_samples: int = 20               # shortest window [samples] (0.2 s at 100 Hz)
    max_gap_s: float = 0.035            # longest stretch without a sample that is interpolated
    gyro_full_scale: float = GYRO_FULL_SCALE
    accel_full_scale: float = ACCEL_FULL_SCALE
    saturation_tolerance: float = 0.005  # fraction of full scale counted as clipped
    refine: bool = False

    def __post_init__(self):
        problems = []
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            problems.append(f"rate_hz must be > 0 (got {self.rate_hz})")
        if len(self.band) != 2 or not (0 <= self.band[0] < self.band[1]):
            problems.append(f"band must be (low, high) with 0 <= low < high (got {self.band})")
        if int(self.min_samples) < 4:
            problems.append(f"min_samples must be >= 4 (got {self.min_samples})")
        if not self.max_gap_s > 0:
            problems.append(f"max_gap_s must be > 0 (got {self.max_gap_s})")
        if not (self.gyro_full_scale > 0 and self.accel_full_scale > 0):
            problems.append("full scales must be > 0")
        if not (0 <= self.saturation_tolerance < 1):
            problems.append(f"saturation_tolerance must be in [0, 1) (got {self.saturation_tolerance})")
        if problems:
            raise ValueError("; ".join(problems))

    @property
    def gyro_threshold(self) -> float:
        return self.gyro_full_scale * (1.0 - self.saturation_tolerance)

    @property
    def accel_threshold(self) -> float:
        return self.accel_full_scale * (1.0 - self.saturation_tolerance)


DEFAULT_CONFIG = FeatureConfig()


@dataclass
class StrideFeatures:
    """The 28-number state of one stride and how it was obtained."""
    vector: np.ndarray              # (28,) float64 with float32-safe values; zeros when invalid
    valid: bool
    reason: str                     # '' when valid, else one of INVALID_REASONS
    sample_count: int               # real samples with t_start <= stamp < t_end
    t_start: float
    t_end: float
    grid_count: int = 0             # M, samples on the nominal grid
    per_channel: dict = field(default_factory=dict)   # channel name -> (7,) Env vector

    @property
    def period(self) -> float:
        return self.t_end - self.t_start


def _invalid(reason, count, t_start, t_end, m=0):
    z = np.zeros(STATE_SIZE)
    return StrideFeatures(vector=z, valid=False, reason=reason, sample_count=int(count), t_start=t_start,
                          t_end=t_end, grid_count=int(m),
                          per_channel={n: z[i * ENV_SIZE:(i + 1) * ENV_SIZE] for i, n in enumerate(CHANNEL_NAMES)})


def saturation_mask(gyro, accel, config: FeatureConfig = DEFAULT_CONFIG) -> np.ndarray:
    """Per sample: True where a used channel (gyro x/y/z, accel x) is at full scale."""
    g = np.abs(np.asarray(gyro, dtype=float).reshape(-1, 3))
    a = np.abs(np.asarray(accel, dtype=float).reshape(-1, 3)[:, 0])
    return (g >= config.gyro_threshold).any(axis=1) | (a >= config.accel_threshold)


def stride_features(stamps, gyro, accel, t_start: float, t_end: float, rate_hz: float = 100.0, *,
                    saturated=None, config: FeatureConfig | None = None, sorted_stamps: bool = False
                    ) -> StrideFeatures:
    """Env vectors of gyro_x, gyro_y, gyro_z, accel_x over [t_start, t_end).

    stamps (N,) [s], gyro (N, 3) [rad/s], accel (N, 3) [m/s^2]: any samples, the window
    is cut from them by stamp (they may extend beyond it). saturated: optional (N,) bool
    per sample (else computed from the values and config's thresholds). rate_hz overrides
    config.rate_hz. sorted_stamps=True skips the sort check (the windower's buffer is
    sorted). Malformed arrays raise ValueError; bad data never raises, it gives
    valid=False with a reason.
    """
    cfg = config or DEFAULT_CONFIG
    if rate_hz != cfg.rate_hz:
        cfg = replace(cfg, rate_hz=float(rate_hz))
    rate = cfg.rate_hz
    stamps = np.asarray(stamps, dtype=float).reshape(-1)
    gyro = np.asarray(gyro, dtype=float)
    accel = np.asarray(accel, dtype=float)
    n = stamps.size
    if gyro.shape != (n, 3) or accel.shape != (n, 3):
        raise ValueError(f"need stamps (N,), gyro (N, 3), accel (N, 3); got {stamps.shape}, {gyro.shape}, {accel.shape}")
    t_start = float(t_start)
    t_end = float(t_end)
    span = (t_end - t_start) * rate          # grid points; inf for absurd stamps, NaN for NaN ones
    if not (math.isfinite(span) and span > 0):
        return _invalid("bad_window", 0, t_start, t_end)
    m = int(math.ceil(span - 1e-6))
    if m < cfg.min_samples:
        return _invalid("too_short", 0, t_start, t_end, m)
    if not sorted_stamps and n > 1 and np.any(np.diff(stamps) < 0):
        order = np.argsort(stamps, kind="stable")
        stamps, gyro, accel = stamps[order], gyro[order], accel[order]
        if saturated is not None:
            saturated = np.asarray(saturated)[order]
    period = 1.0 / rate
    last_grid = t_start + (m - 1) * period
    # real samples of the window (for sample_count): t_start - period/4 .. t_end (rounded to the grid)
    i0 = int(np.searchsorted(stamps, t_start - 0.25 * period, side="left"))
    i1 = int(np.searchsorted(stamps, t_end - 0.25 * period, side="left"))
    count = i1 - i0
    if count <= 0:
        return _invalid("no_samples", 0, t_start, t_end, m)
    # The window's own samples [i0, i1) decide whether it is valid: the env passes exactly those,
    # the node's buffer holds more, and both must agree. A neighbour on each side, if close and
    # clean, only helps the interpolation at the edges.
    own = stamps[i0:i1]
    own_gaps = np.diff(own)
    longest = max(own_gaps.max() if own_gaps.size else 0.0, own[0] - t_start, last_grid - own[-1])
    if longest > cfg.max_gap_s + 1e-9:
        return _invalid("gap", count, t_start, t_end, m)

    def usable(k: int) -> bool:
        if not (np.isfinite(gyro[k]).all() and math.isfinite(accel[k, 0])):
            return False
        return not bool(saturated[k] if saturated is not None else saturation_mask(gyro[k], accel[k], cfg)[0])
    j0 = i0 - 1 if i0 > 0 and stamps[i0 - 1] >= t_start - cfg.max_gap_s and usable(i0 - 1) else i0
    j1 = i1 + 1 if i1 < n and stamps[i1] <= last_grid + cfg.max_gap_s and usable(i1) else i1
    ts = stamps[j0:j1]
    gaps = np.diff(ts)
    if np.any(gaps <= 0):   # duplicate stamps: keep the last sample of each stamp
        keep = np.append(gaps > 0, True)
        idx = np.arange(j0, j1)[keep]
        ts = stamps[idx]
    else:
        idx = slice(j0, j1)
    raw = np.empty((4, ts.size))
    raw[0:3] = gyro[idx].T
    raw[3] = accel[idx][:, 0]
    # the neighbours are usable (checked above), so these checks see the window's own samples
    if not np.isfinite(raw).all():
        return _invalid("non_finite", count, t_start, t_end, m)
    if saturated is not None:
        sat = bool(np.any(np.asarray(saturated)[idx]))
    else:
        sat = bool(np.any(np.abs(raw[0:3]) >= cfg.gyro_threshold) or np.any(np.abs(raw[3]) >= cfg.accel_threshold))
    if sat:
        return _invalid("saturated", count, t_start, t_end, m)
    grid = t_start + np.arange(m) * period
    if ts.size == m and abs(ts[0] - t_start) < 1e-6 and abs(ts[-1] - last_grid) < 1e-6 \
            and np.all(np.abs(gaps - period) < 1e-6):
        win = raw  # already on the grid
    else:
        win = np.empty((4, m))
        for c in range(4):
            win[c] = np.interp(grid, ts, raw[c])
    env = env_vectors(win, rate, band=cfg.band, refine=cfg.refine)
    if not np.isfinite(env).all() or np.abs(env).max() > 3e38:
        return _invalid("non_finite", count, t_start, t_end, m)
    vec = env.reshape(-1)
    return StrideFeatures(vector=vec, valid=True, reason="", sample_count=count, t_start=t_start, t_end=t_end,
                          grid_count=m, per_channel={name: env[i] for i, name in enumerate(CHANNEL_NAMES)})


class StrideWindower:
    """A bounded, time-sorted buffer of IMU samples that cuts stride windows by stamp.

    Stored as a doubled ring (arrays of 2 x capacity, compacted when the end is reached)
    so that any window is one contiguous, sorted slice: no copy to cut, O(1) amortised
    push. Samples that arrive out of order are inserted at their stamp; a sample with
    the same stamp as one already held replaces it. A stamp more than `reset_jump_s`
    older than the newest sample (a simulation reset, a clock jump) clears the buffer.
    """

    def __init__(self, capacity: int = 2000, config: FeatureConfig | None = None, reset_jump_s: float = 1.0):
        if int(capacity) < 8:
            raise ValueError(f"capacity must be >= 8 samples; got {capacity}")
        self.config = config or DEFAULT_CONFIG
        self.capacity = int(capacity)
        self.reset_jump_s = float(reset_jump_s)
        self._t = np.empty(2 * self.capacity)
        self._g = np.empty((2 * self.capacity, 3))
        self._a = np.empty((2 * self.capacity, 3))
        self._s = np.zeros(2 * self.capacity, dtype=bool)
        self._lo = 0
        self._hi = 0
        self.counts = {"pushed": 0, "out_of_order": 0, "duplicate": 0, "dropped_old": 0, "resets": 0}

    def __len__(self) -> int:
        return self._hi - self._lo

    def clear(self) -> None:
        self._lo = self._hi = 0

    @property
    def latest_stamp(self) -> float:
        return float(self._t[self._hi - 1]) if len(self) else -math.inf

    @property
    def oldest_stamp(self) -> float:
        return float(self._t[self._lo]) if len(self) else math.inf

    def push(self, stamp: float, gyro, accel, saturated: bool | None = None) -> None:
        """Add one sample. saturated=None: computed from the values and config thresholds."""
        stamp = float(stamp)
        if not math.isfinite(stamp):
            raise ValueError(f"sample stamp must be finite; got {stamp}")
        g0, g1, g2 = gyro
        a0, a1, a2 = accel
        if saturated is None:
            c = self.config
            saturated = (abs(g0) >= c.gyro_threshold or abs(g1) >= c.gyro_threshold
                         or abs(g2) >= c.gyro_threshold or abs(a0) >= c.accel_threshold)
        self.counts["pushed"] += 1
        if len(self) and stamp <= self._t[self._hi - 1]:
            last = self._t[self._hi - 1]
            if stamp < last - self.reset_jump_s:
                self.clear()
                self.counts["resets"] += 1
            else:
                seg = self._t[self._lo:self._hi]
                pos = self._lo + int(np.searchsorted(seg, stamp, side="left"))
                if abs(self._t[pos] - stamp) < 1e-9:
                    self.counts["duplicate"] += 1
                    self._write(pos, stamp, (g0, g1, g2), (a0, a1, a2), saturated)
                    return
                self.counts["out_of_order"] += 1
                self._make_room()
                pos = self._lo + int(np.searchsorted(self._t[self._lo:self._hi], stamp, side="left"))
                for arr in (self._t, self._g, self._a, self._s):
                    arr[pos + 1:self._hi + 1] = arr[pos:self._hi].copy()
                self._hi += 1
                self._write(pos, stamp, (g0, g1, g2), (a0, a1, a2), saturated)
                return
        self._make_room()
        self._write(self._hi, stamp, (g0, g1, g2), (a0, a1, a2), saturated)
        self._hi += 1

    def _write(self, i, stamp, g, a, s):
        self._t[i] = stamp
        self._g[i] = g
        self._a[i] = a
        self._s[i] = bool(s)

    def _make_room(self) -> None:
        if len(self) >= self.capacity:       # full: forget the oldest
            self._lo += 1
            self.counts["dropped_old"] += 1
        if self._hi >= 2 * self.capacity:    # compact to the front
            n = len(self)
            for arr in (self._t, self._g, self._a, self._s):
                arr[:n] = arr[self._lo:self._hi]
            self._lo, self._hi = 0, n

    def arrays(self):
        """Views (stamps, gyro, accel, saturated) of the buffered samples, time-sorted."""
        sl = slice(self._lo, self._hi)
        return self._t[sl], self._g[sl], self._a[sl], self._s[sl]

    def first_stamp_from(self, t: float) -> float:
        """The first buffered stamp >= t (inf if there is none)."""
        seg = self._t[self._lo:self._hi]
        i = int(np.searchsorted(seg, float(t), side="left"))
        return float(seg[i]) if i < seg.size else math.inf

    def ready(self, t_start: float, t_end: float) -> bool:
        """True once a sample near (or after) the last grid point of [t_start, t_end) has arrived."""
        period = 1.0 / self.config.rate_hz
        span = (float(t_end) - float(t_start)) * self.config.rate_hz   # Python floats: inf, no warning
        if not (math.isfinite(span) and span > 0):
            return True   # nothing to wait for: window() flags it 'bad_window' (a NaN must not block the queue)
        m = max(1, int(math.ceil(span - 1e-6)))
        return self.latest_stamp >= t_start + (m - 1) * period - 0.5 * period

    def window(self, t_start: float, t_end: float) -> StrideFeatures:
        """The stride features of [t_start, t_end) from the buffered samples."""
        t, g, a, s = self.arrays()
        return stride_features(t, g, a, t_start, t_end, self.config.rate_hz, saturated=s,
                               config=self.config, sorted_stamps=True)
