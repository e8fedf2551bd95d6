"""`nermo video --policy PATH|open-loop --terrain SPEC [--seed S] [--out F.gif] [--fps F] [--size WxH]`:
one evaluation episode as an animated GIF (nermo_policy.episode_video).
`nermo video --bag BAG [--terrain SPEC] ...`: the episode a bag of the stack recorded (its
/odom/ground_truth and /joint_states), e.g. out/demo/episode. A bag cut short is filmed up to its
last complete record, with a warning on stderr and exit code 3, as `nermo replay` does."""
from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from nermo_cli import CliError, check_number, check_output, check_seed, check_terrain

HELP = ("film one evaluation episode (the one `eval --episodes 1 --seed S` scores), or a recorded bag's, "
        "as an animated GIF")


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", default=None,
                   help="run directory, SB3 .zip, exported .npz, or 'open-loop' (the baseline). "
                        ".zip/.pkl are pickles: load only files you trust")
    p.add_argument("--terrain", default=None, help="terrain spec, e.g. stairs:step_height=0.015")
    p.add_argument("--seed", type=int, default=None, help="the episode's seed, as eval's --seed (default 1000)")
    p.add_argument("--bag", default=None,
                   help="film this rosbag2 bag of the stack instead (needs /odom/ground_truth and /joint_states; "
                        "the terrain comes from sim_node's /diagnostics in it unless --terrain is given)")
    from nermo_policy.decoder import GAITS
    p.add_argument("--gait", default=None, choices=sorted(GAITS),
                   help="footfall pattern (default: the policy's training gait, else the task's)")
    p.add_argument("--max-strides", type=int, default=None, metavar="N",
                   help="end the episode after N strides instead of the task file's (not the protocol)")
    p.add_argument("--fixed-base", action="store_true",
                   help="with --bag: hold the trunk still (as on a bench stand) and draw only the joint angles; "
                        "for a bag of the real robot, which has no body pose")
    p.add_argument("--out", default="out/episode.gif", help="the GIF to write (default out/episode.gif; out/ is git-ignored)")
    p.add_argument("--fps", type=float, default=10.0,
                   help="frames per second of simulated time, 0.1-50, taken to a whole number of 10 ms control "
                        "ticks per frame (15 -> 14.3); the GIF plays in real time (default 10)")
    p.add_argument("--size", default="480x270", metavar="WxH", help="frame size in pixels (default 480x270)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from nermo_policy import episode_video
    if args.bag is not None:
        given = [o for o, v in (("--policy", args.policy), ("--seed", args.seed), ("--gait", args.gait),
                                ("--max-strides", args.max_strides)) if v is not None]
        if given:
            raise CliError(f"--bag films what the bag recorded; {', '.join(given)} {'is' if len(given) == 1 else 'are'} "
                           "for a new episode: leave {} out".format('it' if len(given) == 1 else 'them'))
    elif not args.policy or not args.terrain:
        raise CliError("need --policy PATH|open-loop and --terrain SPEC (or --bag BAG)")
    elif args.fixed_base:
        raise CliError("--fixed-base is for --bag BAG (a recorded episode of the real robot)")
    seed = 1000 if args.seed is None else args.seed
    check_seed("--seed", seed)
    try:
        every = episode_video.ticks_per_frame(args.fps)        # control ticks per frame
    except ValueError as exc:
        raise CliError(f"--{exc}") from None
    try:
        size = episode_video.parse_size(args.size)
    except ValueError as exc:
        raise CliError(f"--size: {exc}") from None
    if args.max_strides is not None:
        check_number("--max-strides", args.max_strides, 1, note=" (or left out for the task file's)")
    if args.bag is None:        # the longest episode's frames must fit in memory: known before it is filmed
        from nermo_policy.reward import RewardTask
        family = check_terrain(args.terrain).name
        strides = args.max_strides or RewardTask.for_terrain(family).max_strides
        longest = (strides + 1) * episode_video.LONGEST_STRIDE_S * 100 / every + 2
        try:
            episode_video.check_memory(int(longest), size)
        except ValueError as exc:
            raise CliError(f"--fps {args.fps:g} --size {args.size}: {exc}") from None
    check_output("--out", args.out, suffixes=(".gif",))
    try:
        episode_video.check_rendering()
    except RuntimeError as exc:
        raise CliError(str(exc)) from None
    if args.bag is not None:
        return _film_bag(args, every, size)
    from nermo_policy.evaluate import evaluation_env
    from nermo_policy.policy_io import PolicyFileError, load_policy_checked
    try:
        policy = load_policy_checked(args.policy)
    except PolicyFileError as exc:
        raise CliError(str(exc)) from None
    env = evaluation_env(policy, args.terrain, seed=seed, max_strides=args.max_strides, gait=args.gait,
                         render_mode="rgb_array", render_size=size)
    bar = None
    if not args.no_progress:
        from tqdm import tqdm
        bar = tqdm(total=env.max_strides, desc=f"video {args.terrain}", unit="stride", leave=False)

    def progress(done, _total):
        if bar is not None:
            bar.update(done - bar.n)
    try:
        frames, captions, ep = episode_video.record_episode(env, policy, seed, every_ticks=every,
                                                            progress=progress)
    finally:
        if bar is not None:
            bar.close()
        env.close()
    outcome = episode_video.outcome_text(ep)
    name = getattr(policy, "source", "") or policy.kind
    if Path(name).name == "policy.npz":        # a run or policies/ directory: its name says more
        name = str(Path(name).parent)
    path = episode_video.write_gif(
        frames, args.out, frame_ms=10 * every,
        header=f"{name}\n{args.terrain}, seed {seed}",
        lines=[episode_video.caption_text(c, env.max_strides) for c in captions], footer=outcome.upper()[:1] + outcome[1:])
    same = ["eval", "--policy", args.policy, "--terrain", args.terrain, "--episodes", "1", "--seed", str(seed)]
    same += ["--gait", args.gait] if args.gait else []
    same += ["--max-strides", str(args.max_strides)] if args.max_strides is not None else []
    print(f"episode (seed {seed}): {outcome}; the same episode as `./nermo {shlex.join(same)}`")
    print(f"wrote {path} ({len(frames)} frames at {100.0 / every:.3g} fps, {path.stat().st_size / 1e6:.1f} MB)")
    return 0


def _film_bag(args, every: int, size) -> int:
    from nermo_policy import episode_video
    try:
        motion = episode_video.read_bag_motion(args.bag, fixed_base=args.fixed_base)
    except episode_video.BagVideoError as exc:
        raise CliError(str(exc)) from None
    for line in motion["problems"]:            # a bag cut short: filmed up to its last complete record
        print(f"nermo video: warning: {line}", file=sys.stderr)
    if args.terrain is None and motion["terrain"] is None and args.fixed_base:
        motion["terrain"] = "flat"              # a bench: the floor under the stand
    if args.terrain is None and motion["terrain"] is None:
        raise CliError(f"bag {args.bag} names no terrain (no sim_node /diagnostics in it): give --terrain SPEC")
    if args.terrain is None:
        terrain = str(check_terrain(motion["terrain"], "the bag's terrain"))
    else:
        terrain = str(check_terrain(args.terrain))
        if motion["terrain"] is not None and terrain != str(check_terrain(motion["terrain"], "the bag's terrain")):
            print(f"nermo video: warning: the bag was recorded on {motion['terrain']}; drawing it on --terrain {terrain}",
                  file=sys.stderr)
    t = motion["odom_t"]
    try:
        episode_video.check_memory(int((t[-1] - t[0]) * 100 / every) + 1, size)
    except ValueError as exc:
        raise CliError(f"bag {args.bag}, --fps {args.fps:g} --size {args.size}: {exc}") from None
    held = ", trunk held still" if args.fixed_base else ""
    try:
        path, n_frames = episode_video.film_bag(motion, terrain, args.out, size=size, every_ticks=every,
                                                header=f"bag {args.bag}\n{terrain}{held}")
    except episode_video.BagVideoError as exc:
        raise CliError(str(exc)) from None
    what = f"joint states ({t.size} samples; the trunk held still)" if args.fixed_base else f"ground truth ({t.size} poses)"
    print(f"bag {args.bag}: {t[-1] - t[0]:.1f} s of {what}, {len(motion['stride_t'])} "
          f"/gait/stride messages, on {terrain}")
    print(f"wrote {path} ({n_frames} frames at {100.0 / every:.3g} fps, {path.stat().st_size / 1e6:.1f} MB)")
    return 3 if motion["problems"] else 0     # filmed from what a damaged bag holds: as `nermo replay`
