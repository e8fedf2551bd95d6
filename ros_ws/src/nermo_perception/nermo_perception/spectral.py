"""The paper's Section III on one window of one channel: FFT, 0.1-10 Hz band, IFFT,
the full Fourier-series reconstruction (eq. sum_fuc) and the two dominant sinusoids
(eq. two_sin), as plain numpy. No ROS import.

Conventions (the one place they are written down; docs/perception.md repeats them):

* A window holds N samples x[n] taken at t_n = n / rate_hz, n = 0..N-1; t = 0 is the
  window start. Its duration is T = N / rate_hz.
* The FFT bins are f_k = k / T (k = 0..N//2): the frequency resolution of a window is
  1/T. For a one-stride window (T = 0.5-2 s for the 0.5-2 Hz gaits) that is 0.5-2 Hz,
  so every non-DC bin up to 10 Hz is a harmonic of the stride frequency; the gait's own
  periodic content lands exactly on bins, anything non-periodic (a terrain change
  inside the stride) leaks into neighbouring bins.
* Each bin k (not DC, not Nyquist) is the sinusoid A_k sin(2 pi f_k t + phi_k) with
  A_k = 2 |X_k| / N and phi_k = arg(X_k) + pi/2, wrapped into (-pi, pi].
* The band keeps bins with band[0] <= f_k <= band[1], DC excluded. With a one-stride
  window the lowest non-zero bin is already >= 0.5 Hz, so "0.1 Hz" in practice means
  "everything but DC".
* C is the window's DC offset (its mean). The band-pass removes it, but for the
  forward accelerometer it is the gravity component along the body, i.e. the slope,
  which is what ramps and stairs change: the project reads the paper's C as the DC.
* Env(x) = [F(f1), F(f2), f1, f2, phi1, phi2, C]: f1 the in-band bin of largest
  amplitude, f2 the second largest (ties go to the lower frequency), F in the signal's
  units, f in Hz, phi in radians, C in the signal's units.
* refine=True (off by default) estimates the two sinusoids between bins: the largest
  in-band peak, its frequency interpolated (Jacobsen's three-bin estimator with
  Candan's correction), fitted alone; the largest peak of the remainder likewise; then
  a joint Gauss-Newton least-squares fit of C + both sines, frequencies free within the
  band (see _refined). C stays the window mean. Use it when the window is not one
  period of the signal (e.g. fixed-period windowing that does not match the gait).
  It costs ~20x the default and needs components >= ~1 cycle long and >= ~1.5 bins apart.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

DEFAULT_BAND = (0.1, 10.0)
ENV_FIELDS = ("amplitude_1", "amplitude_2", "frequency_1", "frequency_2", "phase_1", "phase_2", "offset")
ENV_SIZE = len(ENV_FIELDS)
_TINY = 1e-12


def wrap_phase(phi):
    """Wrap angles into (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(phi, dtype=float), 2.0 * np.pi)


def _check(samples, rate_hz, band):
    x = np.asarray(samples, dtype=float)
    if x.ndim not in (1, 2):
        raise ValueError(f"samples must be 1-D (one channel) or 2-D (channels, samples); got shape {x.shape}")
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz must be a positive finite number; got {rate_hz!r}")
    lo, hi = band
    if not (0.0 <= lo < hi):
        raise ValueError(f"band must be (low, high) with 0 <= low < high [Hz]; got {band!r}")
    n = x.shape[-1]
    if n < 4:
        raise ValueError(f"a window needs at least 4 samples; got {n}")
    return x


def band_mask(n: int, rate_hz: float, band=DEFAULT_BAND) -> np.ndarray:
    """Boolean mask over the rfft bins of an n-sample window: in band and not DC."""
    return _bins(int(n), float(rate_hz), (float(band[0]), float(band[1])))[0].copy()


@lru_cache(maxsize=64)
def _bins(n: int, rate_hz: float, band: tuple):
    """(mask, in-band bin numbers, amplitude scale per bin) for one window length (cached)."""
    f = np.arange(n // 2 + 1) * (rate_hz / n)
    m = (f >= band[0]) & (f <= band[1])
    m[0] = False
    s = np.full(n // 2 + 1, 2.0 / n)
    s[0] = 1.0 / n
    if n % 2 == 0:
        s[-1] = 1.0 / n
    for arr in (m, s):
        arr.setflags(write=False)
    idx = np.flatnonzero(m)
    idx.setflags(write=False)
    return m, idx, s


def _amplitude_scale(n: int) -> np.ndarray:
    return _bins(int(n), 1.0, (0.0, 1.0))[2]


def env_vectors(samples, rate_hz: float, *, band=DEFAULT_BAND, refine: bool = False) -> np.ndarray:
    """Env vectors of several channels at once: samples (channels, N) -> (channels, 7).

    Same conventions as env_vector; vectorised over channels (the fast path for the
    4-channel stride state). Raises ValueError on malformed input; NaN/Inf in samples
    propagate (check finiteness before, as stride_features does).
    """
    x = _check(samples, rate_hz, band)
    one = x.ndim == 1
    x = np.atleast_2d(x)
    n = x.shape[1]
    spec = np.fft.rfft(x, axis=1)
    mask, idx, ascale = _bins(n, float(rate_hz), (float(band[0]), float(band[1])))
    out = np.zeros((x.shape[0], ENV_SIZE))
    out[:, 6] = spec[:, 0].real / n
    if idx.size == 0:
        return out[0] if one else out
    if refine:
        amp_all = np.abs(spec) * ascale
        for c in range(x.shape[0]):
            out[c, :6] = _refined(x[c], spec[c], amp_all[c], mask, n, rate_hz, band)
    else:
        zb = spec[:, idx]
        amp = np.abs(zb) * ascale[idx]
        # stable sort on -amp: ties go to the lower frequency
        order = np.argsort(-amp, axis=1, kind="stable")[:, :2]
        if order.shape[1] == 1:
            order = np.concatenate([order, order], axis=1)
        rows = np.arange(x.shape[0])[:, None]
        a = amp[rows, order]
        phi = wrap_phase(np.angle(zb[rows, order]) + np.pi / 2)
        # a phase of a (numerically) zero component is meaningless: make it 0, deterministically
        phi[a <= 1e-9 * (a[:, :1] + _TINY)] = 0.0
        out[:, 0:2] = a
        out[:, 2:4] = idx[order] * (rate_hz / n)
        out[:, 4:6] = phi
        if idx.size == 1:
            out[:, 1] = 0.0
    return out[0] if one else out


def env_vector(samples, rate_hz: float, *, refine: bool = False, band=DEFAULT_BAND) -> np.ndarray:
    """The paper's Env(x) of one channel over one window, shape (7,):
    [F(f1), F(f2), f1, f2, phi1, phi2, C] for x(t) ~ C + sum_i F(f_i) sin(2 pi f_i t + phi_i),
    t = 0 at the window start (see the module docstring for every convention)."""
    x = np.asarray(samples, dtype=float)
    if x.ndim != 1:
        raise ValueError(f"env_vector takes one channel (a 1-D array); got shape {x.shape}")
    return env_vectors(x, rate_hz, band=band, refine=refine)


def _interp_freq(spec, k, n, rate_hz):
    """Frequency of the peak at bin k, between bins: Jacobsen's three-bin estimator with
    Candan's bias correction for the rectangular window."""
    d = 0.0
    if 0 < k < spec.size - 1:
        xm, x0, xp = spec[k - 1], spec[k], spec[k + 1]
        den = 2 * x0 - xm - xp
        if abs(den) > 0:
            d = float(np.clip(np.tan(np.pi / n) / (np.pi / n) * np.real((xm - xp) / den), -0.5, 0.5))
    return (k + d) * rate_hz / n


def _fit_sines(x, t, freqs, fmin, fmax, step_max, iterations):
    """Gauss-Newton least squares of C + sum_i a_i sin(w_i t) + b_i cos(w_i t), the
    frequencies free within [fmin, fmax]; returns (freqs, coef, cost)."""
    n = x.size

    def design(fr):
        cols = []
        for f in fr:
            w = 2 * np.pi * f * t
            cols += [np.sin(w), np.cos(w)]
        return np.stack(cols + [np.ones(n)], axis=1)

    fr = np.clip(np.array(freqs, dtype=float), fmin, fmax)
    d = design(fr)
    coef = np.linalg.lstsq(d, x, rcond=None)[0]
    best = (fr.copy(), coef, float(np.sum((x - d @ coef) ** 2)))
    k = fr.size
    for _ in range(iterations):
        jac_f = [2 * np.pi * t * (coef[2 * i] * np.cos(2 * np.pi * f * t) - coef[2 * i + 1] * np.sin(2 * np.pi * f * t))
                 for i, f in enumerate(fr)]
        jac = np.concatenate([d, np.stack(jac_f, axis=1)], axis=1)
        step = np.linalg.lstsq(jac, x - d @ coef, rcond=None)[0]
        fr = np.clip(fr + np.clip(step[2 * k + 1:], -step_max, step_max), fmin, fmax)
        d = design(fr)
        coef = np.linalg.lstsq(d, x, rcond=None)[0]
        cost = float(np.sum((x - d @ coef) ** 2))
        if cost < best[2]:
            converged = np.max(np.abs(fr - best[0])) < 1e-7
            best = (fr.copy(), coef, cost)
            if converged:
                break
    return best


def _refined(x, spec, amp, mask, n, rate_hz, band, iterations=10):
    """refine=True: greedy two-component estimate, then a joint fit.
    1. the largest in-band bin, its frequency interpolated between bins, fitted alone;
    2. the largest in-band bin of what is left, interpolated the same way;
    3. Gauss-Newton least squares of C + both sinusoids (frequencies free, within the band)
       on the raw window. The raw window, not the band-passed one: an off-bin sinusoid
       leaks into DC and out-of-band bins, which the band-pass would cut and so bend the
       fit; out-of-band noise is nearly orthogonal to in-band sinusoids anyway.
    Needs each component to span about a cycle and the two to lie >= ~1.5 bins apart.
    Returns [F1, F2, f1, f2, phi1, phi2]."""
    idx = np.flatnonzero(mask)
    t = np.arange(n) / rate_hz
    df = rate_hz / n
    fmin, fmax = max(0.5 * df, band[0]), band[1]
    k1 = int(idx[np.argmax(amp[idx])])
    f1, c1, _ = _fit_sines(x, t, [_interp_freq(spec, k1, n, rate_hz)], fmin, fmax, 0.5 * df, iterations)
    w = 2 * np.pi * f1[0] * t
    rest = x - (c1[0] * np.sin(w) + c1[1] * np.cos(w) + c1[2])
    rspec = np.fft.rfft(rest)
    ramp = np.abs(rspec[idx])
    ramp[np.abs(idx * df - f1[0]) < df] = -1.0      # not the first component again
    k2 = int(idx[np.argmax(ramp)]) if idx.size > 1 else k1
    f2 = _interp_freq(rspec, k2, n, rate_hz)
    fr, coef, _ = _fit_sines(x, t, [f1[0], f2], fmin, fmax, 0.5 * df, iterations)
    if abs(fr[0] - fr[1]) < 0.5 * df:                # merged into one: keep the greedy start
        fr, coef, _ = _fit_sines(x, t, [f1[0], f2], fmin, fmax, 0.5 * df, 0)
    res = np.zeros(6)
    for i in range(2):
        s, c = coef[2 * i], coef[2 * i + 1]
        res[i] = np.hypot(s, c)                 # s sin + c cos = A sin(w t + phi)
        res[4 + i] = wrap_phase(np.arctan2(c, s)) if res[i] > _TINY else 0.0
        res[2 + i] = fr[i]
    if res[1] > res[0]:
        res = res[[1, 0, 3, 2, 5, 4]]
    return res


def two_sine(env, t) -> np.ndarray:
    """Evaluate eq. (two_sin): C + F1 sin(2 pi f1 t + phi1) + F2 sin(2 pi f2 t + phi2)."""
    e = np.asarray(env, dtype=float)
    t = np.asarray(t, dtype=float)
    return (e[6] + e[0] * np.sin(2 * np.pi * e[2] * t + e[4])
            + e[1] * np.sin(2 * np.pi * e[3] * t + e[5]))


@dataclass(frozen=True)
class WindowAnalysis:
    """Every intermediate of Section III for one channel and window (for figures and tests)."""
    t: np.ndarray            # [s] sample times, 0 at window start
    raw: np.ndarray          # the samples (Fig. 3a)
    freqs: np.ndarray        # [Hz] rfft bin frequencies
    spectrum: np.ndarray     # complex rfft
    amplitude: np.ndarray    # single-sided sine amplitude per bin (Fig. 3b)
    phase: np.ndarray        # [rad] sine-convention phase per bin
    band: np.ndarray         # bool mask of kept bins (Fig. 3c)
    filtered: np.ndarray     # o'(t): IFFT of the band (zero mean; Fig. 3d)
    reconstruction: np.ndarray  # eq. sum_fuc with every kept bin, plus C (Fig. 3e)
    env: np.ndarray          # Env(x), (7,) (Fig. 3f: f1, f2)
    two_sine: np.ndarray     # eq. two_sin evaluated at t (Fig. 3g)

    @property
    def offset(self) -> float:
        return float(self.env[6])


def analyse_window(samples, rate_hz: float, *, band=DEFAULT_BAND, refine: bool = False) -> WindowAnalysis:
    """All of Section III for one channel and one window (slower than env_vector)."""
    x = _check(samples, rate_hz, band)
    if x.ndim != 1:
        raise ValueError(f"analyse_window takes one channel (a 1-D array); got shape {x.shape}")
    n = x.size
    t = np.arange(n) / rate_hz
    spec = np.fft.rfft(x)
    freqs = np.arange(spec.size) * (rate_hz / n)
    amp = np.abs(spec) * _amplitude_scale(n)
    phase = wrap_phase(np.angle(spec) + np.pi / 2)
    mask = band_mask(n, rate_hz, band)
    filtered = np.fft.irfft(np.where(mask, spec, 0.0), n)
    env = env_vector(x, rate_hz, band=band, refine=refine)
    kept = np.flatnonzero(mask)
    recon = env[6] + (amp[kept, None] * np.sin(2 * np.pi * freqs[kept, None] * t + phase[kept, None])).sum(axis=0)
    return WindowAnalysis(t=t, raw=x, freqs=freqs, spectrum=spec, amplitude=amp, phase=phase, band=mask,
                          filtered=filtered, reconstruction=recon, env=env, two_sine=two_sine(env, t))
