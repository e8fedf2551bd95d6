"""Watching an episode: the env's render(), episode_video's filmed episode (the very episode
the protocol scores) and its GIF."""
import numpy as np
import pytest

from nermo_policy import episode_video
from nermo_policy.env import NermoTerrainEnv
from nermo_policy.evaluate import evaluation_env, run_episode
from nermo_policy.policy_io import load_policy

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
    for size in [(8, 64), (2000, 100), (96.5, 64), "96x64"]:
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
    policy = load_policy("policies/stairs10/policy.npz")
    terrain = "stairs:step_height=0.01"
    scored = run_episode(evaluation_env(policy, terrain, seed=5, max_strides=4), policy, 5)
    env = evaluation_env(policy, terrain, seed=5, max_strides=4, render_mode="rgb_array", render_size=SIZE)
    seen = []
    frames, captions, filmed = episode_video.record_episode(env, policy, 5, every_ticks=20,
                                                            progress=lambda done, total: seen.append((done, total)))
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
