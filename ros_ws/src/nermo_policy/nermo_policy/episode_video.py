"""Watch an evaluation episode: frames of the robot from a camera that follows it, as an
animated GIF (`./nermo video`), and the env's `render()`.

The episode is the protocol's (evaluate.evaluation_env and run_episode): with the same policy,
terrain and seed it is bit for bit the episode `./nermo eval ... --seed S --episodes 1`
scores. The env is stepped tick by tick (the same physics as its one-block strides, checked
by the env's tests), and every `every_ticks` control ticks (10 ms each) a frame is rendered
offscreen (MUJOCO_GL, egl by default in scripts/env.sh; software rendering on a machine
without a GPU, ~40 ms a frame at 480 x 270). Shadows and reflections are off: they cost 5x
the time and show nothing about the gait.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

MIN_SIZE = 16                   # [px] the smallest frame side
MAX_FPS = 50.0                  # browsers play GIF delays under 20 ms at 100 ms: faster would not be real time
MIN_FPS = 0.1                   # a GIF delay is 16 bits of 10 ms; one frame per 10 s is plenty
LONGEST_STRIDE_S = 2.0          # the decoder's slowest stride (f' >= 0.5 Hz): bounds an episode's frames
MEMORY_LIMIT = 4 * 2 ** 30      # [bytes] of frames a film may keep before it is written


def check_size(size) -> tuple[int, int]:
    """(width, height) in whole pixels, from 16 up to the model's offscreen buffer (1280 x 720)."""
    from nermo_sim.model import OFFSCREEN_SIZE
    W, H = OFFSCREEN_SIZE
    if (not isinstance(size, (tuple, list)) or len(size) != 2
            or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in size)):
        raise ValueError(f"render size must be (width, height), two whole numbers of pixels, got {size!r}")
    w, h = int(size[0]), int(size[1])
    if not (MIN_SIZE <= w <= W and MIN_SIZE <= h <= H):
        raise ValueError(f"render size must be {MIN_SIZE}-{W} wide and {MIN_SIZE}-{H} high (the offscreen buffer), "
                         f"got {w} x {h}")
    return w, h


def check_rendering() -> None:
    """RuntimeError naming MUJOCO_GL unless MuJoCo can open an offscreen GL context here (checked
    before a film starts; scripts/setup.sh installs EGL and Mesa where they are missing)."""
    import os

    import mujoco
    try:
        ctx = mujoco.GLContext(MIN_SIZE, MIN_SIZE)
        ctx.make_current()
        ctx.free()
    except Exception as exc:        # noqa: BLE001 - mujoco raises several kinds; all mean "cannot render"
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RuntimeError(f"MuJoCo cannot render offscreen here (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}: "
                           f"{first}); make setup installs EGL and Mesa (libegl1 libegl-mesa0 libgl1-mesa-dri)") from None


def ticks_per_frame(fps: float) -> int:
    """Control ticks (10 ms) between frames for `fps` frames per second of simulated time, in
    [MIN_FPS, MAX_FPS]: the nearest whole number of ticks, so the rate is 100 / that."""
    if not (math.isfinite(fps) and MIN_FPS <= fps <= MAX_FPS):
        raise ValueError(f"fps must be {MIN_FPS:g}-{MAX_FPS:g} (GIF frame delays are whole 10 ms ticks; browsers "
                         f"slow delays under 20 ms down), got {fps:g}")
    return round(100.0 / fps)                   # 2 .. 1000 ticks


def check_memory(n_frames: int, size) -> None:
    """ValueError if `n_frames` frames of `size` would not fit in MEMORY_LIMIT (frames are kept
    until the GIF is written)."""
    need = n_frames * size[0] * size[1] * 3
    if need > MEMORY_LIMIT:
        raise ValueError(f"up to {n_frames} frames of {size[0]} x {size[1]} would need {need / 2 ** 30:.1f} GiB of "
                         f"memory (the limit is {MEMORY_LIMIT / 2 ** 30:.0f} GiB): lower the fps or the size")


def parse_size(text: str) -> tuple[int, int]:
    """'480x270' -> (480, 270); ValueError saying what is allowed."""
    parts = str(text).lower().split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise ValueError(f"size must be WIDTHxHEIGHT in pixels, e.g. 480x270, got {text!r}")
    return check_size((int(parts[0]), int(parts[1])))


class ChaseCamera:
    """Offscreen frames of a Simulation from behind the robot on its right and above, looking at its
    trunk along the terrain's intended heading there (so on the spiral it turns with the path, and
    the walls do not hide the feet)."""

    DISTANCE = 0.6              # [m] from the trunk
    ELEVATION = -25.0           # [deg] looking down
    AZIMUTH_FROM_HEADING = 60.0  # [deg] 0 = from straight behind; + swings the camera to the robot's right

    def __init__(self, width: int = 480, height: int = 270):
        self.width, self.height = check_size((width, height))
        self._renderer = None
        self._model = None

    def _renderer_for(self, model):
        import mujoco
        if self._model is not model:        # a terrain mix: each terrain has its own model
            self.close()
            self._renderer = mujoco.Renderer(model, self.height, self.width)
            for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
                self._renderer.scene.flags[flag] = 0        # kept by every update_scene after
            self._model = model
        return self._renderer

    def frame(self, sim) -> np.ndarray:
        import mujoco
        r = self._renderer_for(sim.model)
        pos = sim.base_position()
        heading = sim.terrain.heading_at(pos)
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = pos
        cam.distance = self.DISTANCE
        cam.elevation = self.ELEVATION
        cam.azimuth = math.degrees(heading) + self.AZIMUTH_FROM_HEADING
        r.update_scene(sim.data, cam)
        return r.render().copy()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
        self._renderer = None
        self._model = None


def record_episode(env, policy, seed: int, every_ticks: int = 10, progress=None):
    """Run one protocol episode of `policy` in `env` (a NermoTerrainEnv made with
    render_mode='rgb_array', or gym.make's wrapper of one), rendering a frame at the start of the
    walk, every `every_ticks` control ticks and where the episode ends (unless it diverged: the
    simulation has reset itself by then). Returns (frames: list of (H, W, 3) uint8, captions: one
    dict per frame, the episode's evaluate.run_episode result). `progress`: called with
    (strides, max_strides) after each stride."""
    from nermo_policy.env import NermoTerrainEnv
    from nermo_policy.evaluate import run_episode
    env = getattr(env, "unwrapped", env)
    if not isinstance(env, NermoTerrainEnv):
        raise ValueError(f"record_episode films a NermoTerrainEnv, got {type(env).__name__}")
    if env.render_mode != "rgb_array":
        raise ValueError("record_episode needs an env made with render_mode='rgb_array'")
    if not (isinstance(every_ticks, (int, np.integer)) and every_ticks >= 1):
        raise ValueError(f"every_ticks must be a whole number >= 1, got {every_ticks!r}")
    frames, captions = [], []
    ticks = [0]

    def film(result):
        ticks[0] += 1
        if ticks[0] % every_ticks == 0:
            frames.append(env.render())
            walk = env.walk_state()
            walk["strides"] += 1                # the stride being walked
            captions.append(walk)
        return result

    class Filmed:
        """The policy; its first action starts the film (reset and the standing stride are done)."""

        def act(self, obs):
            walk = env.walk_state()
            if walk["strides"] == 0 and not frames:
                frames.append(env.render())
                captions.append(walk)
            elif progress is not None:
                progress(walk["strides"], env.max_strides)
            return policy.act(obs)

    # hook each terrain's simulation (a mix has several), on top of any hook already there
    # (fall_report and open_loop_sweep use the same idiom), and restore exactly what was there
    saved = []
    for sim in env._sims:
        own = vars(sim).get("step")
        saved.append((sim, own))
        inner = sim.step

        def step_and_film(targets, _inner=inner, _sim=sim):
            res = _inner(targets)
            # a diverged tick has already reset the simulation: no frame of the start pose
            return film(res) if frames and _sim is env.sim and not res.diverged else res
        sim.step = step_and_film
    old_tick_mode = env.tick_by_tick
    env.tick_by_tick = True             # every tick through sim.step: the same physics (the env's tests)
    try:
        episode = run_episode(env, Filmed(), seed)
    finally:
        env.tick_by_tick = old_tick_mode
        for sim, own in saved:
            if own is None:
                del sim.step
            else:
                sim.step = own
    if episode["reason"] != "diverged":
        frames.append(env.render())          # where the episode ended, captioned with its outcome
        captions.append({"time_s": episode["time_s"], "strides": episode["strides"], "progress_m": episode["progress_m"]})
    if progress is not None:
        progress(episode["strides"], env.max_strides)
    return frames, captions, episode


def outcome_text(episode: dict) -> str:
    """'success after 52 strides, 59.0 s, progress 3.04 m' (a diverged episode has no time or progress)."""
    if episode["reason"] == "diverged":
        return f"diverged after {episode['strides']} strides (MuJoCo's state blew up; the simulation reset itself)"
    return (f"{episode['reason']} after {episode['strides']} strides, {episode['time_s']:.1f} s, "
            f"progress {episode['progress_m']:.2f} m")


def caption_text(caption: dict, max_strides: int | None = None) -> str:
    of = f"/{max_strides}" if max_strides is not None else ""
    return (f"stride {caption['strides']:>2}{of}   t {caption['time_s']:5.1f} s   "
            f"progress {caption['progress_m']:5.2f} m")


def write_gif(frames, path, frame_ms: int, header: str = "", lines=(), footer: str = "") -> Path:
    """An animated GIF of `frames` at `frame_ms` per frame (GIF stores hundredths of a second:
    frame_ms must be a multiple of 10), the `header` on every frame, `lines[i]` on frame i and the
    `footer` (the episode's outcome) on the last frame, which is held for at least 2 s."""
    from PIL import Image, ImageDraw, ImageFont
    if not frames:
        raise ValueError("no frames to write")
    if frame_ms < 10 or frame_ms % 10 or frame_ms > 655350:
        raise ValueError(f"frame_ms must be a multiple of 10 ms up to 655350 (GIF timing), got {frame_ms}")
    font = ImageFont.load_default(size=max(10, frames[0].shape[0] // 22))
    # one palette for the whole episode, from frames spread over it: the GIF's frames then differ
    # only where the picture does (a third smaller than a palette per frame, and 10x faster)
    picks = frames[::max(1, len(frames) // 12)]
    sample = Image.fromarray(np.concatenate([np.asarray(f, dtype=np.uint8) for f in picks], axis=0))
    palette = sample.quantize(colors=128, method=Image.Quantize.MEDIANCUT)
    images = []
    for i, f in enumerate(frames):
        im = Image.fromarray(np.asarray(f, dtype=np.uint8))
        d = ImageDraw.Draw(im)
        text = "\n".join(t for t in (header, lines[i] if i < len(lines) else "",
                                     footer if i == len(frames) - 1 else "") if t)
        if text:
            d.multiline_text((7, 6), text, fill=(0, 0, 0), font=font, spacing=3)
            d.multiline_text((6, 5), text, fill=(255, 255, 255), font=font, spacing=3)
        images.append(im.quantize(palette=palette, dither=Image.Dither.NONE))      # 1 byte a pixel from here
    durations = [frame_ms] * len(images)
    durations[-1] = max(frame_ms, 2000)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, save_all=True, append_images=images[1:], duration=durations, loop=0, optimize=True)
    return path


# ---------------------------------------------------------------------------- a recorded episode
class BagVideoError(ValueError):
    """A bag this module cannot film: what is missing, in one line."""


BENCH_LIFT = 0.04               # [m] the trunk above its standing height with fixed_base: the feet swing free


def read_bag_motion(path, fixed_base: bool = False) -> dict:
    """What a bag of the stack says about the robot's motion: the sim's ground-truth pose
    (/odom/ground_truth: stamps, positions (N, 3), quaternions wxyz (N, 4)), /joint_states (stamps,
    names, positions (M, J)), /gait/stride (stamps and stride_index) and the terrain sim_node names
    on /diagnostics (None if it never did). Sorted by header stamp.

    fixed_base: the trunk held still, as on a bench stand, whatever pose the bag has: a bag of the
    real robot (serial_bridge) has joint states but no body pose, and this films what its servos
    did (the frame times are then the joint states'). "problems": what stopped the reading of a
    bag cut short (nermo_perception.bagio.BagReader), [] for a whole one."""
    import nermo_topics
    from nermo_perception.bagio import BagError, BagReader, nermo_typestore
    from nermo_topics.stamps import to_seconds
    store = nermo_typestore()
    want = (nermo_topics.ODOM_GROUND_TRUTH, nermo_topics.JOINT_STATES, nermo_topics.STRIDE, nermo_topics.DIAGNOSTICS)
    odom, joints, strides, terrain, names = [], [], [], None, None
    try:
        with BagReader(path) as bag:        # a bag cut short (a killed recorder) is read up to its last record
            have = set(bag.topics)
            if nermo_topics.JOINT_STATES not in have:
                raise BagVideoError(f"bag {path} has no {nermo_topics.JOINT_STATES}: filming needs the joint angles; "
                                    f"it has {', '.join(sorted(have)) or 'no topics'}")
            if nermo_topics.ODOM_GROUND_TRUTH not in have and not fixed_base:
                raise BagVideoError(f"bag {path} has no {nermo_topics.ODOM_GROUND_TRUTH}: no body pose (a bag of the "
                                    f"real robot has none); film it with the trunk held still (--fixed-base); it has "
                                    f"{', '.join(sorted(have)) or 'no topics'}")
            if fixed_base:
                want = (None, *want[1:])
            for msg in bag.messages({t for t in want if t}):
                m = store.deserialize_cdr(msg.data, msg.msgtype)
                if msg.topic == want[0]:
                    p, q = m.pose.pose.position, m.pose.pose.orientation
                    odom.append((to_seconds(m.header.stamp), p.x, p.y, p.z, q.w, q.x, q.y, q.z))
                elif msg.topic == want[1]:
                    if names is None:
                        names = list(m.name)
                    if list(m.name) == names and len(m.position) == len(names):
                        joints.append((to_seconds(m.header.stamp), *m.position))
                elif msg.topic == want[2]:
                    strides.append((to_seconds(m.header.stamp), m.stride_index))
                elif terrain is None:
                    for s in m.status:
                        if s.name.startswith("nermo_sim"):
                            terrain = next((kv.value for kv in s.values if kv.key == "terrain"), None)
            problems = list(bag.problems)
    except (BagError, OSError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise BagVideoError(f"cannot read bag {path} ({first}); give a rosbag2 bag directory (mcap or sqlite3)") from None
    if not joints or not (odom or fixed_base):
        raise BagVideoError(f"bag {path}: no {'/joint_states' if not joints else '/odom/ground_truth'} messages to film")
    j = np.array(sorted(joints), float)
    if fixed_base:                  # the trunk level at the origin at each joint state's stamp (record_bag lifts it)
        o = np.zeros((j.shape[0], 8))
        o[:, 0], o[:, 4] = j[:, 0], 1.0
    else:
        o = np.array(sorted(odom), float)
    g = np.array(sorted(strides), float).reshape(-1, 2)
    return {"odom_t": o[:, 0], "position": o[:, 1:4], "quat": o[:, 4:8], "joint_t": j[:, 0],
            "joint_names": names, "joint_position": j[:, 1:], "stride_t": g[:, 0], "stride_index": g[:, 1].astype(int),
            "terrain": terrain, "fixed_base": bool(fixed_base), "problems": problems}


def record_bag(motion: dict, terrain: str, size=(480, 270), every_s: float = 0.1):
    """Frames of a recorded episode (read_bag_motion), every `every_s` seconds of its stamps from
    the first pose on: the robot posed as the bag says (the latest pose and joint angles at or before
    each frame time; kinematics only, no physics). Captions: the time from the first pose, the
    decoder's stride_index in progress (/gait/stride; 0 before the first) and the progress along
    the terrain from the first pose. Returns (frames, captions)."""
    if not (math.isfinite(every_s) and every_s > 0):
        raise ValueError(f"every_s must be > 0, got {every_s}")
    import mujoco
    from nermo_sim import Simulation
    sim = Simulation(terrain, seed=0)
    m, d = sim.model, sim.data
    unknown = [n for n in motion["joint_names"] if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) < 0]
    if unknown:
        raise BagVideoError(f"the bag's /joint_states names joints the model lacks: {', '.join(unknown)}")
    qadr = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in motion["joint_names"]]
    if motion.get("fixed_base"):    # on a stand above the start: the height the bag could not give
        motion = dict(motion, position=np.tile([0.0, 0.0, sim.stand_height + BENCH_LIFT], (motion["odom_t"].size, 1)))
    t0, t1 = motion["odom_t"][0], motion["odom_t"][-1]
    camera = ChaseCamera(*size)
    start_progress = sim.terrain.progress(motion["position"][0])
    frames, captions = [], []
    try:
        for t in np.arange(t0, t1 + 1e-9, every_s):
            i = max(0, int(np.searchsorted(motion["odom_t"], t + 1e-9)) - 1)
            k = max(0, int(np.searchsorted(motion["joint_t"], t + 1e-9)) - 1)
            d.qpos[0:3] = motion["position"][i]
            d.qpos[3:7] = motion["quat"][i]
            d.qpos[qadr] = motion["joint_position"][k]
            mujoco.mj_forward(m, d)
            frames.append(camera.frame(sim))
            g = int(np.searchsorted(motion["stride_t"], t + 1e-9)) - 1      # the decoder's stride in progress
            captions.append({"time_s": float(t - t0), "strides": int(motion["stride_index"][g]) if g >= 0 else 0,
                             "progress_m": float(sim.terrain.progress(motion["position"][i]) - start_progress)})
    finally:
        camera.close()
    return frames, captions


def film_bag(motion: dict, terrain: str, out, size=(480, 270), every_ticks: int = 10, header: str = "") -> tuple[Path, int]:
    """record_bag's frames of `motion`, every `every_ticks` control ticks, as a GIF at `out` that
    plays in real time with each frame's caption (`./nermo video --bag`, `make demo`'s GIF).
    Returns (the GIF's path, the number of frames)."""
    frames, captions = record_bag(motion, terrain, size=size, every_s=every_ticks * 0.01)
    path = write_gif(frames, out, frame_ms=10 * every_ticks, header=header, lines=[caption_text(c) for c in captions])
    return path, len(frames)
