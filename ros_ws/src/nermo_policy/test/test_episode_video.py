"""Watching an episode: the env's render(), episode_video's filmed episode (the very episode
the protocol scores) and its GIF."""
from pathlib import Path
import numpy as np
import pytest

from nermo_policy import episode_video
from nermo_policy.env import NermoTerrainEnv
from nermo_policy.evaluate import evaluation_env, run_episode
from nermo_policy.policy_io import load_policy

ROOT = Path(__file__).resolve().parents[4]     # the repository: colcon test runs from the package folder

SIZE = (96, 64)


def test_render_gives_the_robot_from_a_camera_that_follows_it():
    env = NermoTerrainEnv("flat", seed=0, max_strides=3, render_mode="rgb_array", render_size=SIZE)
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (64, 96, 3) and first.dtype == np.uint8 and first.std() > 5      # not a blank frame
    for _ in range(2):
        env.step(np.zeros(12, dtype=np.float32))
    assert not np.array_equal(env.render(), first)          # the robot moved
    env.close()


def test_render_without_a_mode_is_none_and_a_wrong_mode_or_size_is_refused():
    env = NermoTerrainEnv("flat", seed=0, max_strides=1)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
    with pytest.raises(ValueError, match=r"render_mode must be one of \['rgb_array'\]"):
        NermoTerrainEnv("flat", render_mode="human")
    for size in [(8, 64), (2000, 100), (96.5, 64), "96x64", ("96", "64"), (True, 64), (96, 64, 3)]:
        with pytest.raises(ValueError, match="render size"):
            NermoTerrainEnv("flat", render_mode="rgb_array", render_size=size)


def test_gymnasium_render_check_passes():
    from gymnasium.utils.env_checker import check_env
    env = NermoTerrainEnv("flat", seed=0, max_strides=2, render_mode="rgb_array", render_size=SIZE)
    check_env(env)


@pytest.mark.parametrize("text, size", [("480x270", (480, 270)), ("96X64", (96, 64))])
def test_sizes_parse(text, size):
    assert episode_video.parse_size(text) == size


@pytest.mark.parametrize("text", ["480", "480x", "axb", "480x270x3", "-480x270", "10x10"])
def test_bad_sizes_say_what_is_allowed(text):
    with pytest.raises(ValueError, match="WIDTHxHEIGHT|16-1280"):
        episode_video.parse_size(text)


def test_the_filmed_episode_is_the_episode_the_protocol_scores(tmp_path):
    policy = load_policy(ROOT / "policies/stairs10/policy.npz")
    terrain = "stairs:step_height=0.01"
    scored = run_episode(evaluation_env(policy, terrain, seed=5, max_strides=4), policy, 5)
    env = evaluation_env(policy, terrain, seed=5, max_strides=4, render_mode="rgb_array", render_size=SIZE)
    seen = []
    frames, captions, filmed = episode_video.record_episode(env, policy, 5, every_ticks=20,
                                                            progress=lambda done, total: seen.append((done, total)))
    env.close()
    assert filmed == scored                     # filming changes nothing in the episode
    assert env.tick_by_tick is False and "step" not in vars(env.sim)      # the env is left as it was
    # a frame at the start, one every 20 ticks (0.2 s) of the walk, one at the end
    walk_ticks = round(filmed["time_s"] / 0.01)
    assert len(frames) == len(captions) == 1 + walk_ticks // 20 + 1
    assert [c["strides"] for c in captions] == sorted(c["strides"] for c in captions)
    assert captions[-1]["strides"] == 4 and seen[-1] == (4, 4)
    assert all(b["time_s"] > a["time_s"] for a, b in zip(captions[1:-2], captions[2:-1]))
    path = episode_video.write_gif(frames, tmp_path / "e.gif", frame_ms=200, header="h",
                                   lines=[episode_video.caption_text(c, 4) for c in captions], footer="done")
    from PIL import Image
    with Image.open(path) as gif:
        assert gif.n_frames == len(frames) and gif.size == SIZE
        assert gif.info["duration"] == 200
        gif.seek(gif.n_frames - 1)
        assert gif.info["duration"] == 2000     # the outcome's frame is held


def test_record_needs_a_rendering_env_and_whole_ticks():
    policy = load_policy("open-loop")
    with pytest.raises(ValueError, match="render_mode='rgb_array'"):
        episode_video.record_episode(evaluation_env(policy, "flat", max_strides=1), policy, 0)
    env = evaluation_env(policy, "flat", max_strides=1, render_mode="rgb_array", render_size=SIZE)
    with pytest.raises(ValueError, match="every_ticks"):
        episode_video.record_episode(env, policy, 0, every_ticks=0)
    with pytest.raises(ValueError, match="multiple of 10"):
        episode_video.write_gif([np.zeros((16, 16, 3), np.uint8)], "x.gif", frame_ms=15)


# ---------------------------------------------------------------------------- a recorded bag
JOINTS = ["lf_hip", "lf_knee", "rf_hip", "rf_knee", "lh_hip", "lh_knee", "rh_hip", "rh_knee",
          "spine_flex", "spine_tilt", "head_yaw", "head_pitch", "tail_yaw"]


def write_stack_bag(path, seconds=1.0, knee=0.8, terrain="ramp:slope_deg=5", odom=True):
    """A rosbag2 bag as the stack records it: 100 Hz ground truth walking 0.1 m/s along x, joint
    states (every knee at `knee`), a stride every 0.5 s and sim_node's diagnostics naming the terrain."""
    from nermo_perception.bagio import nermo_typestore
    from rosbags.rosbag2 import StoragePlugin, Writer
    store = nermo_typestore()
    T = store.types

    def header(t):
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=int(t), nanosec=int(round((t % 1) * 1e9))),
                                        frame_id="")
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        co = w.add_connection("/odom/ground_truth", "nav_msgs/msg/Odometry", typestore=store) if odom else None
        cj = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=store)
        cs = w.add_connection("/gait/stride", "nermo_msgs/msg/StrideEvent", typestore=store)
        cd = w.add_connection("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", typestore=store)
        diag = T["diagnostic_msgs/msg/DiagnosticArray"](header=header(0.0), status=[T["diagnostic_msgs/msg/DiagnosticStatus"](
            level=b"\x00"[0], name="nermo_sim: sim_node", message="running", hardware_id="mujoco",
            values=[T["diagnostic_msgs/msg/KeyValue"](key="terrain", value=terrain)])])
        w.write(cd, 0, store.serialize_cdr(diag, diag.__msgtype__))
        for n in range(1, int(seconds * 100) + 1):
            t = n * 0.01
            if odom:
                pose = T["geometry_msgs/msg/PoseWithCovariance"](
                    pose=T["geometry_msgs/msg/Pose"](
                        position=T["geometry_msgs/msg/Point"](x=0.1 * t, y=0.0, z=0.07),
                        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)),
                    covariance=np.zeros(36))
                twist = T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                                                       angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)),
                    covariance=np.zeros(36))
                o = T["nav_msgs/msg/Odometry"](header=header(t), child_frame_id="base_link", pose=pose, twist=twist)
                w.write(co, int(t * 1e9), store.serialize_cdr(o, o.__msgtype__))
            q = np.array([knee if "knee" in j else 0.0 for j in JOINTS])
            js = T["sensor_msgs/msg/JointState"](header=header(t), name=JOINTS, position=q, velocity=np.zeros(13),
                                                 effort=np.zeros(13))
            w.write(cj, int(t * 1e9), store.serialize_cdr(js, js.__msgtype__))
            if n % 50 == 0:
                a = T["nermo_msgs/msg/FootPolarAction"](header=header(t), stride_index=n // 50, rho=np.zeros(4),
                                                        theta=np.zeros(4), frequency=np.zeros(4))
                ev = T["nermo_msgs/msg/StrideEvent"](header=header(t), stride_index=n // 50, period=0.5,
                                                     previous_start=t - 0.5, action=a)
                w.write(cs, int(t * 1e9), store.serialize_cdr(ev, ev.__msgtype__))
    return path


def test_a_recorded_bag_is_filmed_as_it_was_recorded(tmp_path):
    motion = episode_video.read_bag_motion(write_stack_bag(tmp_path / "a", knee=0.8))
    assert motion["terrain"] == "ramp:slope_deg=5" and motion["joint_names"] == JOINTS
    frames, captions = episode_video.record_bag(motion, motion["terrain"], size=SIZE, every_s=0.2)
    assert len(frames) == len(captions) == 5            # 0.01 s .. 1.00 s every 0.2 s
    assert [c["strides"] for c in captions] == [0, 0, 0, 1, 1]      # the stride_index of /gait/stride at 0.5 s
    assert np.allclose([c["progress_m"] for c in captions], [0.0, 0.02, 0.04, 0.06, 0.08])
    bent = episode_video.read_bag_motion(write_stack_bag(tmp_path / "b", knee=1.6))
    other, _ = episode_video.record_bag(bent, bent["terrain"], size=SIZE, every_s=0.2)
    assert not np.array_equal(frames[0], other[0])      # the joint angles of the bag are drawn


def test_a_bag_without_ground_truth_is_refused_unless_the_trunk_is_held(tmp_path):
    with pytest.raises(episode_video.BagVideoError, match="has no /odom/ground_truth: no body pose.*--fixed-base"):
        episode_video.read_bag_motion(write_stack_bag(tmp_path / "real", odom=False))
    with pytest.raises(episode_video.BagVideoError, match="give a rosbag2 bag directory"):
        episode_video.read_bag_motion(tmp_path)


def test_video_of_a_bag_from_the_cli(tmp_path, capsys):
    from nermo_cli.__main__ import main
    bag = write_stack_bag(tmp_path / "bag", seconds=0.5)
    out = tmp_path / "bag.gif"
    assert main(["video", "--bag", str(bag), "--out", str(out), "--size", "64x48", "--fps", "10"]) == 0
    printed = capsys.readouterr().out
    assert "0.5 s of ground truth (50 poses), 1 /gait/stride messages, on ramp:slope_deg=5" in printed
    from PIL import Image
    with Image.open(out) as gif:
        assert gif.n_frames == 5 and gif.info["duration"] == 100
    assert main(["video", "--bag", str(bag), "--policy", "open-loop", "--out", str(out)]) == 2
    assert "--policy is for a new episode" in capsys.readouterr().err


def test_a_gym_made_env_is_filmed_and_a_hook_already_on_the_simulation_still_sees_every_tick():
    import gymnasium as gym
    policy = load_policy("open-loop")
    env = gym.make("NermoTerrain-v0", terrain="flat", seed=1, max_strides=2, render_mode="rgb_array", render_size=SIZE)
    sim = env.unwrapped.sim
    seen = []
    plain = sim.step

    def counting(targets):          # e.g. fall_report's hook
        seen.append(sim.time)
        return plain(targets)
    sim.step = counting
    env.unwrapped.tick_by_tick = True
    scored = run_episode(env.unwrapped, policy, 1)
    before = len(seen)
    frames, _, filmed = episode_video.record_episode(env, policy, 1, every_ticks=25)
    env.close()
    assert filmed == scored and len(seen) == 2 * before       # the hook saw the filmed episode's ticks too
    assert vars(sim)["step"] is counting                         # and is put back as it was
    assert len(frames) == 1 + round(filmed["time_s"] / 0.01) // 25 + 1


def test_a_diverged_episode_says_so_without_a_time():
    text = episode_video.outcome_text({"reason": "diverged", "strides": 3, "time_s": float("nan"),
                                       "progress_m": float("nan")})
    assert text.startswith("diverged after 3 strides") and "nan" not in text


@pytest.mark.parametrize("fps, ticks", [(10, 10), (5, 20), (15, 7), (50, 2), (0.1, 1000)])
def test_fps_is_a_whole_number_of_ticks(fps, ticks):
    assert episode_video.ticks_per_frame(fps) == ticks


@pytest.mark.parametrize("fps", [0, 0.05, 51, 100, float("nan"), float("inf")])
def test_fps_outside_what_a_gif_plays_in_real_time_is_refused(fps):
    with pytest.raises(ValueError, match="fps must be 0.1-50"):
        episode_video.ticks_per_frame(fps)


def test_a_tick_that_diverges_gets_no_frame_nor_does_the_reset_after_it():
    """A diverged tick has reset the simulation to its start: filming it would show the start pose."""
    policy = load_policy("open-loop")
    env = evaluation_env(policy, "flat", seed=2, max_strides=3, render_mode="rgb_array", render_size=SIZE)
    sim = env.sim
    plain = sim.step
    walking_ticks = []

    def diverge_on_a_frame_tick(targets):
        res = plain(targets)
        try:
            second_stride = env.walk_state()["strides"] == 1
        except RuntimeError:                                    # reset's standing stride
            second_stride = False
        if second_stride:
            walking_ticks.append(sim.time)
            if len(walking_ticks) == 20:                       # a frame tick with every_ticks=10
                return sim._diverged(sim.data.time)            # what Simulation.step does: reset, say so
        return res
    sim.step = diverge_on_a_frame_tick
    frames, captions, episode = episode_video.record_episode(env, policy, 2, every_ticks=10)
    env.close()
    assert episode["reason"] == "diverged" and episode["strides"] == 2
    assert all(c["time_s"] >= 0 for c in captions) and captions[-1]["strides"] == 2   # the last frame before it
    assert len(frames) == len(captions)


def test_a_bag_without_a_body_pose_is_filmed_on_a_stand_with_fixed_base(tmp_path):
    """The real robot through serial_bridge: joint states, no ground truth. With fixed_base the
    trunk is held above the floor and the joints move as recorded."""
    bent = episode_video.read_bag_motion(write_stack_bag(tmp_path / "a", odom=False, knee=1.6), fixed_base=True)
    straight = episode_video.read_bag_motion(write_stack_bag(tmp_path / "b", odom=False, knee=0.2), fixed_base=True)
    assert bent["fixed_base"] and bent["odom_t"].size == 100
    frames, captions = episode_video.record_bag(bent, "flat", size=SIZE, every_s=0.5)
    other, _ = episode_video.record_bag(straight, "flat", size=SIZE, every_s=0.5)
    assert len(frames) == 2 and not np.array_equal(frames[0], other[0])      # the knees are drawn
    assert all(c["progress_m"] == 0.0 for c in captions)


def test_video_of_a_real_robot_bag_from_the_cli(tmp_path, capsys):
    from nermo_cli.__main__ import main
    bag = write_stack_bag(tmp_path / "real", seconds=0.5, odom=False)
    out = tmp_path / "real.gif"
    assert main(["video", "--bag", str(bag), "--out", str(out), "--size", "64x48"]) == 2
    assert "film it with the trunk held still (--fixed-base)" in capsys.readouterr().err
    assert main(["video", "--bag", str(bag), "--fixed-base", "--out", str(out), "--size", "64x48"]) == 0
    assert "0.5 s of joint states (50 samples; the trunk held still)" in capsys.readouterr().out
    assert main(["video", "--policy", "open-loop", "--terrain", "flat", "--fixed-base", "--out", str(out)]) == 2
    assert "--fixed-base is for --bag" in capsys.readouterr().err
