"""`nermo figures --bag BAG --out DIR`: the paper's Fig. 3 panels for one stride and channel,
and a Fig. 4-style plot of the Env parameters over the strides of a recorded bag.
`nermo figures --runs RUN_DIR [RUN_DIR ...] --out PNG`: training curves like the paper's
Fig. 6 from `./nermo train` run directories (nermo_policy.curves), one line per run.
`nermo figures --policies DIR [DIR ...] --out PNG`: Fig. 6 laid out as the paper's, one column
per terrain family, each policy with its whole curriculum chain (its stages' run directories
found through their `init_from` in --search).
A bag cut short is drawn from what it holds, with a warning on stderr and exit code 3, as
`nermo replay` does."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from nermo_cli import FIGURE_SUFFIXES, CliError, check_number, check_output

HELP = ("draw the perception figures (paper Fig. 3 panels, Fig. 4-style Env over strides) from a rosbag2 bag, "
        "or training curves (Fig. 6) with --runs")


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bag", default=None, help="rosbag2 bag directory (mcap or sqlite3) with /imu/data_raw")
    p.add_argument("--runs", nargs="+", default=None, metavar="RUN_DIR",
                   help="instead of --bag: ./nermo train run directories -> training curves PNG at --out")
    p.add_argument("--policies", nargs="+", default=None, metavar="DIR",
                   help="instead of --bag: trained policy/run directories -> one column per terrain family, "
                        "each with its curriculum chain")
    p.add_argument("--search", nargs="+", default=None, metavar="DIR",
                   help="with --policies: folders whose run directories may hold the chains' stages "
                        "(default: the policies' own folders and results/unshipped)")
    p.add_argument("--window", type=int, default=50, help="with --runs/--policies: moving-average window [episodes]")
    p.add_argument("--out", required=True, help="directory for the PNGs (created); with --runs/--policies: the PNG file")
    p.add_argument("--stride", type=int, default=None, help="stride index for Fig. 3 (default: the first one)")
    p.add_argument("--channel", default="gyro_y",
                   help="gyro_x, gyro_y, gyro_z or accel_x (default gyro_y: the paper's gyro_x, pitch rate)")
    p.add_argument("--stride-period", type=float, default=None,
                   help="[s] window the IMU by this fixed period (needed when the bag has no /gait/stride)")
    p.add_argument("--synthetic", action="store_true",
                   help="first write a synthetic gait bag (terrain change halfway) at --bag, then draw from it")
    p.add_argument("--refine", action="store_true", help="refine the peak frequencies between bins")


def windows_of(bag, stride_period):
    """The bag's IMU arrays, [(stride index, t_start, t_end)] from its StrideEvents (else by a fixed
    period), and its problems (a bag cut short: one line each, already printed as warnings)."""
    from nermo_perception import bagio
    if stride_period is not None:
        check_number("--stride-period", stride_period, above=True, note=" s")
    problems = []
    try:
        if stride_period is None:
            (stamps, gyro, accel), events = bagio.read_imu_and_strides(bag, problems=problems)
        else:
            stamps, gyro, accel = bagio.read_imu(bag, problems=problems)
    except ValueError as exc:               # the bag lacks the IMU topic
        raise CliError(str(exc)) from None
    except (bagio.BagError, OSError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CliError(f"cannot read bag {bag} ({first}); --bag takes a rosbag2 bag directory (mcap or sqlite3)") from None
    for line in problems:                   # a bag cut short: drawn from what it holds
        print(f"nermo figures: warning: {line}", file=sys.stderr)
    if stamps.size == 0:
        raise CliError(f"bag {bag} has no IMU messages")
    if stride_period is not None:
        span = stamps[-1] - stamps[0]
        wins = [(i, stamps[0] + i * stride_period, stamps[0] + (i + 1) * stride_period)
                for i in range(int(span // stride_period))]
        if not wins:
            raise CliError(f"the bag's IMU covers {span:.2f} s, less than one --stride-period of {stride_period:g} s")
    else:
        wins = [(int(r[0]) - 1, float(r[2]), float(r[1])) for r in events if r[0] >= 1]
        if not wins:
            raise CliError(f"bag {bag} has no /gait/stride events: give --stride-period SECONDS")
    return stamps, gyro, accel, wins, problems


def run_curves(args: argparse.Namespace) -> int:
    from nermo_policy.curves import RunDirError, plot_policies, plot_runs, run_pool
    if sum(bool(x) for x in (args.bag, args.runs, args.policies)) > 1:
        raise CliError("give one of --bag, --runs and --policies")
    if args.search and not args.policies:
        raise CliError("--search goes with --policies")
    check_number("--window", args.window, 1)
    check_output("--out", args.out, suffixes=FIGURE_SUFFIXES)
    for d in args.search or ():
        if not Path(d).is_dir():
            raise CliError(f"--search: no directory {d}")
    try:
        if args.runs:
            out = plot_runs(args.runs, args.out, window=args.window)
        else:
            for d in args.policies:
                if not Path(d).is_dir():
                    raise CliError(f"--policies: no directory {d}")
            pool = run_pool(args.policies, args.search)
            out = plot_policies(args.policies, args.out, pool=pool, window=args.window)
    except RunDirError as exc:
        raise CliError(str(exc)) from None
    print(f"wrote {out}")
    return 0


def run(args: argparse.Namespace) -> int:
    if args.runs or args.policies:
        return run_curves(args)
    if not args.bag:
        raise CliError("need --bag BAG (perception figures), or --runs RUN_DIR ... or --policies DIR ... (training curves)")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from nermo_perception import CHANNEL_NAMES, PAPER_NAMES, FeatureConfig, analyse_window, stride_features, two_sine
    from nermo_perception import bagio

    if args.channel not in CHANNEL_NAMES:
        raise CliError(f"--channel must be one of {', '.join(CHANNEL_NAMES)}; got '{args.channel}'")
    bag = Path(args.bag)
    check_output("--out", args.out, directory=True)
    if args.synthetic:
        check_output("--bag", bag, directory=True)
        if bag.exists():
            raise CliError(f"--synthetic would overwrite {bag}; remove it or choose another --bag")
        bagio.write_synthetic_bag(bag, 24.0)
        print(f"wrote synthetic bag {bag}")
    if not bag.exists():
        raise CliError(f"no bag at {bag}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stamps, gyro, accel, wins, problems = windows_of(bag, args.stride_period)
    cfg = FeatureConfig(refine=args.refine)
    ch = CHANNEL_NAMES.index(args.channel)
    units = "m/s²" if args.channel.startswith("accel") else "rad/s"
    feats = [(i, stride_features(stamps, gyro, accel, a, b, config=cfg)) for i, a, b in wins]

    # ---- Fig. 3: one stride, one channel ------------------------------------------------
    by_index = {i: (a, b) for i, a, b in wins}
    idx = wins[0][0] if args.stride is None else args.stride
    if idx not in by_index:
        raise CliError(f"--stride {idx} not in the bag; strides {wins[0][0]}..{wins[-1][0]}")
    a, b = by_index[idx]
    f = stride_features(stamps, gyro, accel, a, b, config=cfg)
    if not f.valid:
        raise CliError(f"stride {idx} is invalid ({f.reason}); choose another --stride")
    sel = (stamps >= a - 0.0025) & (stamps < b - 0.0025)
    src = gyro[:, ch] if ch < 3 else accel[:, 0]
    x = np.interp(a + np.arange(f.grid_count) / cfg.rate_hz, stamps, src)
    w = analyse_window(x, cfg.rate_hz, refine=args.refine)
    e = w.env
    fig, ax = plt.subplots(4, 2, figsize=(12, 11))
    ax = ax.ravel()
    ax[0].plot(stamps[sel] - a, src[sel], ".-", lw=0.8, ms=3)
    ax[0].set_title(f"(a) raw {args.channel} (paper {PAPER_NAMES[args.channel]}), stride {idx}, T = {b - a:.2f} s")
    ax[0].set_xlabel("t [s] from stride start")
    ax[0].set_ylabel(units)
    ax[1].stem(w.freqs, w.amplitude, basefmt=" ")
    ax[1].set_title(f"(b) FFT: sine amplitude per bin (Δf = 1/T = {w.freqs[1]:.2f} Hz)")
    ax[1].set_xlabel("f [Hz]")
    ax[1].set_ylabel(units)
    ax[2].stem(w.freqs[w.band], w.amplitude[w.band], basefmt=" ")
    ax[2].axvspan(0.1, 10, color="g", alpha=0.08)
    ax[2].set_xlim(0, w.freqs[-1])
    ax[2].set_title("(c) kept band 0.1-10 Hz (DC and > 10 Hz removed)")
    ax[2].set_xlabel("f [Hz]")
    ax[3].plot(w.t, w.raw, color="0.7", lw=0.8, label="raw")
    ax[3].plot(w.t, w.filtered + e[6], label="o'(t) + C (IFFT of the band)")
    ax[3].set_title("(d) filtered signal o'(t)")
    ax[3].legend(fontsize=8)
    ax[4].plot(w.t, w.filtered + e[6], lw=2.5, alpha=0.5, label="o'(t) + C")
    ax[4].plot(w.t, w.reconstruction, "--", label=f"Σ of {int(w.band.sum())} sines + C (eq. sum_fuc)")
    ax[4].set_title("(e) full Fourier-series reconstruction")
    ax[4].legend(fontsize=8)
    amp_band = np.where(w.band, w.amplitude, 0)
    ax[5].bar(w.freqs[w.band], w.amplitude[w.band], width=0.6 * w.freqs[1], color="0.6")
    for k, c in ((2, "C3"), (3, "C1")):
        ax[5].bar([e[k]], [amp_band[np.argmin(np.abs(w.freqs - e[k]))]], width=0.6 * w.freqs[1], color=c,
                  label=f"f{k - 1} = {e[k]:.2f} Hz, F = {e[k - 2]:.3f}")
    ax[5].set_title("(f) the two dominant frequencies")
    ax[5].legend(fontsize=8)
    ax[5].set_xlabel("f [Hz]")
    ax[6].plot(w.t, w.raw, color="0.75", lw=0.8, label="raw")
    ax[6].plot(w.t, w.reconstruction, lw=2, alpha=0.6, label="full reconstruction")
    ax[6].plot(w.t, w.two_sine, "C3", label="two-sine model (eq. two_sin)")
    ax[6].set_title(f"(g) two-sine fit: φ1 = {e[4]:.2f}, φ2 = {e[5]:.2f} rad, C = {e[6]:.3f}")
    ax[6].legend(fontsize=8)
    ax[6].set_xlabel("t [s]")
    ax[7].axis("off")
    ax[7].text(0, 0.95, "Env(x) = [F(f1), F(f2), f1, f2, φ1, φ2, C]\n" + "\n".join(
        f"  {n:>4} = {v: .4f}" for n, v in zip(("F1", "F2", "f1", "f2", "φ1", "φ2", "C"), e)) +
        f"\n\nx(t) ≈ C + Σ F sin(2π f t + φ), t = 0 at stride start\n{f.sample_count} samples, bag {bag.name}",
        va="top", family="monospace", fontsize=10)
    fig.tight_layout()
    p3 = out / f"perception_fig3_{args.channel}_stride{idx}.png"
    fig.savefig(p3, dpi=90)
    plt.close(fig)

    # ---- Fig. 4-style: Env over strides ------------------------------------------------
    valid = [(i, ft) for i, ft in feats if ft.valid]
    if not valid:
        raise CliError("no valid stride in the bag")
    ts = np.array([ft.t_start for _, ft in valid])
    env = np.array([ft.per_channel[args.channel] for _, ft in valid])
    fig, ax = plt.subplots(5, 1, figsize=(12, 12), sharex=True)
    ax[0].plot(stamps, src, color="0.75", lw=0.6, label="raw")
    for (_, ft), e_ in zip(valid, env):
        tt = np.arange(ft.grid_count) / cfg.rate_hz
        ax[0].plot(ft.t_start + tt, two_sine(e_, tt), "C3", lw=1)
    ax[0].set_title(f"{args.channel} (paper {PAPER_NAMES[args.channel]}): raw and per-stride two-sine model")
    ax[0].set_ylabel(units)
    ax[1].plot(ts, env[:, 0], "o-", label="F(f1)")
    ax[1].plot(ts, env[:, 1], "s-", label="F(f2)")
    ax[1].set_ylabel(units)
    ax[1].legend(fontsize=8)
    ax[2].plot(ts, env[:, 2], "o-", label="f1")
    ax[2].plot(ts, env[:, 3], "s-", label="f2")
    ax[2].set_ylabel("Hz")
    ax[2].legend(fontsize=8)
    ax[3].plot(ts, env[:, 4], "o-", label="φ1")
    ax[3].plot(ts, env[:, 5], "s-", label="φ2")
    ax[3].set_ylabel("rad")
    ax[3].legend(fontsize=8)
    ax[4].plot(ts, env[:, 6], "o-", label=f"C of {args.channel}")
    cax = ax[4].twinx()
    cax.plot(ts, [ft.per_channel["accel_x"][6] for _, ft in valid], "C2^-", label="C of accel_x (slope)")
    ax[4].set_ylabel(units)
    cax.set_ylabel("m/s²", color="C2")
    ax[4].legend(loc="upper left", fontsize=8)
    cax.legend(loc="lower right", fontsize=8)
    ax[4].set_xlabel("stride start [s] (bag time)")
    n_invalid = len(feats) - len(valid)
    fig.suptitle(f"Env parameters over {len(valid)} strides ({n_invalid} invalid skipped), bag {bag.name}")
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    p4 = out / f"perception_fig4_{args.channel}.png"
    fig.savefig(p4, dpi=90)
    plt.close(fig)
    print(f"wrote {p3}\nwrote {p4}")
    return 3 if problems else 0          # drawn from what a damaged bag holds: as `nermo replay`
