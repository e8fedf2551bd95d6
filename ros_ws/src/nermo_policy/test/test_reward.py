"""Reward terms against hand-computed values; task-file validation."""
import math

import pytest
import yaml

from nermo_policy.paths import tasks_dir
from nermo_policy.reward import (BASE_TERMS, OPTIONAL_LOSSES, RewardTask, StrideSignals, TaskFileError,
                                 section_schema, sigmoid_reward)
from nermo_sim.terrain import TERRAINS


def signals(**kw):
    base = dict(duration=0.8, forward_velocity=0.0, upward_velocity=0.0, yaw_rate=0.0, heading_deviation=0.0,
                lateral_offset=0.0, max_roll_rate=0.0, tilt=0.0)
    base.update(kw)
    return StrideSignals(**base)


def write_task(tmp_path, mutate):
    raw = yaml.safe_load((tasks_dir() / "ramp.yaml").read_text())
    mutate(raw)
    p = tmp_path / "task.yaml"
    p.write_text(yaml.safe_dump(raw))
    return p


def test_sigmoid_sub_reward_hand_values():
    assert sigmoid_reward(0.0, 2.0, 40.0, 0.0, 0.5) == pytest.approx(0.0)
    # k (1/(1+e^{-alpha(s+beta)}) - gamma) with k=2, alpha=40, beta=-0.05, s=0.1: 2 (1/(1+e^-2) - 0.5)
    assert sigmoid_reward(0.1, 2.0, 40.0, -0.05, 0.5) == pytest.approx(2 * (1 / (1 + math.exp(-2.0)) - 0.5))
    assert sigmoid_reward(-1e6, 3.0, 1.0, 0.0, 0.25) == pytest.approx(-0.75)     # no overflow
    assert sigmoid_reward(1e6, 3.0, 1.0, 0.0, 0.25) == pytest.approx(2.25)


@pytest.mark.parametrize("name", sorted(TERRAINS))
def test_every_task_file_loads(name):
    t = RewardTask.for_terrain(name)
    assert t.name == name and t.fall_penalty == -10.0 and t.max_strides == 60


def test_ramp_reward_terms_against_hand_computed_values():
    t = RewardTask.for_terrain("ramp")
    fv, up = t.sub_rewards["forward_velocity"], t.sub_rewards["upward_velocity"]
    s = signals(forward_velocity=0.08, upward_velocity=0.01, lateral_offset=-0.1, heading_deviation=0.1)
    terms = t.compute(s)
    r_fv = fv.k * (1 / (1 + math.exp(-fv.alpha * (0.08 + fv.beta))) - fv.gamma)
    r_up = up.k * (1 / (1 + math.exp(-up.alpha * (0.01 + up.beta))) - up.gamma)
    l1 = -t.drift.k * (0.1 + t.drift.delta) ** t.drift.alpha + t.drift.beta
    assert terms.sub_rewards["forward_velocity"] == pytest.approx(r_fv)
    assert terms.sub_rewards["upward_velocity"] == pytest.approx(r_up)
    assert terms.L0 == 0.0 and terms.L1 == pytest.approx(l1)
    assert terms.total == pytest.approx(r_fv + r_up + l1) and not terms.fell
    assert "yaw_rate" not in terms.sub_rewards          # not required on ramps
    info = terms.as_info()
    assert info["reward_yaw_rate"] == 0.0 and info["reward_total"] == pytest.approx(terms.total)


def test_heading_loss_and_fall_penalty():
    t = RewardTask.for_terrain("flat")
    turned = t.compute(signals(forward_velocity=0.08, heading_deviation=t.heading_threshold + 0.01))
    straight = t.compute(signals(forward_velocity=0.08, heading_deviation=t.heading_threshold - 0.01))
    assert turned.L0 == -1.0 and straight.L0 == 0.0
    assert turned.total == pytest.approx(straight.total - 1.0)
    fell = t.compute(signals(forward_velocity=0.2, max_roll_rate=t.fall_roll_rate + 0.1))
    assert fell.fell and fell.total == -10.0 and fell.fall_penalty == -10.0
    tipped = t.compute(signals(tilt=t.fall_tilt + 0.1))
    assert tipped.fell and tipped.total == -10.0
    assert not t.compute(signals(max_roll_rate=t.fall_roll_rate - 0.1)).fell


def test_spiral_uses_yaw_rate_and_upward_motion():
    t = RewardTask.for_terrain("spiral")
    assert set(t.sub_rewards) == {"yaw_rate", "upward_velocity"} and t.goal == "platform"
    left = t.compute(signals(yaw_rate=0.15, upward_velocity=0.005))
    right = t.compute(signals(yaw_rate=-0.15, upward_velocity=0.005))
    assert left.total > right.total + 1.0


def test_reward_orders_walking_standing_falling():
    for name in ("flat", "ramp", "stairs"):
        t = RewardTask.for_terrain(name)
        walk = t.compute(signals(forward_velocity=0.08, upward_velocity=0.0)).total
        stand = t.compute(signals()).total
        fall = t.compute(signals(max_roll_rate=100.0)).total
        assert walk > 0.3 and stand < 0 and fall <= -10 < stand - 5


def test_a_platform_goal_is_only_taken_for_a_course_that_ends_on_a_platform(tmp_path):
    # the straight families have no platform to be on: success there is success_progress
    p = write_task(tmp_path, lambda r: r["episode"].update(goal="platform"))
    with pytest.raises(TaskFileError, match=r"episode\.goal 'platform', but terrain family 'stairs' has no top "
                                            r"platform \(only spiral does\); use goal: progress"):
        RewardTask.resolve(p, "stairs")
    with pytest.raises(TaskFileError, match=r"terrain family 'ramp' has no top platform"):
        RewardTask.resolve(RewardTask.for_terrain("spiral"), "ramp")
    assert RewardTask.resolve(p, "spiral").goal == "platform"
    assert RewardTask.resolve(None, "spiral").goal == "platform"


def test_task_file_errors_name_the_file_the_key_and_the_allowed_keys(tmp_path):
    p = write_task(tmp_path, lambda r: r["fall"].pop("roll_rate"))
    with pytest.raises(TaskFileError, match=r"task\.yaml: missing key 'fall\.roll_rate'.*roll_rate, tilt, penalty"):
        RewardTask.load(p)
    p = write_task(tmp_path, lambda r: r["drift"].update(k="ten"))
    with pytest.raises(TaskFileError, match=r"task\.yaml: key 'drift\.k' must be float, got 'ten'"):
        RewardTask.load(p)
    p = write_task(tmp_path, lambda r: r.update(bonus=1))
    with pytest.raises(TaskFileError, match=r"unknown key 'bonus'; allowed keys: name, description, gait, sub_rewards"):
        RewardTask.load(p)
    p = write_task(tmp_path, lambda r: r.update(gait="gallop"))
    with pytest.raises(TaskFileError, match=r"key 'gait' must be one of trot, walk, walk_sway, walk_step, "
                                            r"walk_step_surge, walk_step_surge_early, got 'gallop'"):
        RewardTask.load(p)
    p = write_task(tmp_path, lambda r: r["sub_rewards"].update(sideways={"k": 1, "alpha": 1, "beta": 0, "gamma": 0}))
    with pytest.raises(TaskFileError,
                       match=r"unknown key 'sub_rewards\.sideways'.*forward_velocity, upward_velocity, yaw_rate"):
        RewardTask.load(p)
    p = write_task(tmp_path, lambda r: r["sub_rewards"]["forward_velocity"].pop("gamma"))
    with pytest.raises(TaskFileError, match=r"missing key 'sub_rewards\.forward_velocity\.gamma'"):
        RewardTask.load(p)
    p = write_task(tmp_path, lambda r: r["episode"].update(max_strides=60.5))
    with pytest.raises(TaskFileError, match=r"'episode\.max_strides' must be int"):
        RewardTask.load(p)
    p = write_task(tmp_path, lambda r: r["episode"].update(goal="moon"))
    with pytest.raises(TaskFileError, match=r"'episode\.goal' must be one of progress, platform"):
        RewardTask.load(p)
    p = tmp_path / "broken.yaml"
    p.write_text("name: [unclosed\n")
    with pytest.raises(TaskFileError, match=r"cannot read task file .*broken\.yaml"):
        RewardTask.load(p)
    with pytest.raises(TaskFileError, match=r"no task file for terrain 'moon'; known: flat, ramp, stairs, spiral"):
        RewardTask.for_terrain("moon")


def test_rocking_loss_is_optional_graded_and_round_trips(tmp_path):
    plain = RewardTask.for_terrain("stairs")
    assert plain.rocking is None
    s_rock = signals(forward_velocity=0.05, max_roll_rate=5.5)
    assert plain.compute(s_rock).L2 == 0.0 and plain.compute(s_rock).as_info()["reward_L2"] == 0.0
    p = write_task(tmp_path, lambda r: r.update(rocking={"onset": 4.0, "k": 0.5}))
    t = RewardTask.load(p)
    calm = t.compute(signals(forward_velocity=0.05, max_roll_rate=3.9))
    rocked = t.compute(s_rock)
    assert calm.L2 == 0.0
    assert rocked.L2 == pytest.approx(-0.5 * 1.5 ** 2)                        # -k (5.5 - 4)^2
    assert rocked.total == pytest.approx(sum(rocked.sub_rewards.values()) + rocked.L0 + rocked.L1 - 1.125)
    assert rocked.as_info()["reward_L2"] == pytest.approx(-1.125)
    fell = t.compute(signals(max_roll_rate=t.fall_roll_rate + 0.1))
    assert fell.fell and fell.total == t.fall_penalty and fell.L2 == 0.0     # a fall is P_f alone
    assert RewardTask.from_mapping(t.as_dict(), "again") == t
    assert "rocking" not in plain.as_dict()


def test_rocking_section_errors(tmp_path):
    p = write_task(tmp_path, lambda r: r.update(rocking={"onset": 4.0}))
    with pytest.raises(TaskFileError, match=r"missing key 'rocking\.k'; 'rocking' needs onset, k"):
        RewardTask.load(p)
    p = write_task(tmp_path, lambda r: r.update(rocking={"onset": 4.0, "k": 0.5, "power": 2}))
    with pytest.raises(TaskFileError, match=r"unknown key 'rocking\.power'; allowed keys in 'rocking': onset, k"):
        RewardTask.load(p)
    p = write_task(tmp_path, lambda r: r.update(rocking={"onset": 0.0, "k": 0.5}))
    with pytest.raises(TaskFileError, match=r"'rocking\.onset' must be > 0"):
        RewardTask.load(p)
    p = write_task(tmp_path, lambda r: r.update(rocking=3))
    with pytest.raises(TaskFileError, match=r"section 'rocking' must be a mapping with keys onset, k, got 3"):
        RewardTask.load(p)


def _set(section, **kw):
    return lambda r: r.setdefault(section, {}).update(kw)


# constants of the wrong sign that loaded before: a fall that pays, a heading "loss" that rewards,
# drift that pays, (|l_x| + delta)^1.5 of a negative number (complex: float() fails mid-training)
SIGN_ERRORS = [
    (_set("fall", penalty=10.0), r"task\.yaml: key 'fall\.penalty' must be < 0 \(a fall costs reward\), got 10\.0"),
    (_set("fall", penalty=0), r"key 'fall\.penalty' must be < 0"),
    (_set("heading", loss=1.0), r"key 'heading\.loss' must be <= 0 \(a loss\), got 1\.0"),
    (_set("drift", delta=-0.05, alpha=1.5), r"key 'drift\.delta' must be >= 0 .*, got -0\.05"),
    (_set("drift", k=-5.0), r"key 'drift\.k' must be >= 0 .*, got -5\.0"),
    (_set("drift", alpha=-1.0), r"key 'drift\.alpha' must be > 0 .*, got -1\.0"),
    (_set("rocking", onset=4.0, k=-0.5), r"key 'rocking\.k' must be >= 0 \(L2 is a loss\), got -0\.5"),
    (_set("fall", penalty=float("nan")), r"key 'fall\.penalty' must be float, got nan"),
]


@pytest.mark.parametrize("mutate, match", SIGN_ERRORS, ids=["fall_pays", "fall_free", "heading_pays", "delta_negative",
                                                            "drift_pays", "alpha_negative", "rocking_pays", "nan"])
def test_constants_of_the_wrong_sign_are_refused(tmp_path, mutate, match):
    with pytest.raises(TaskFileError, match=match):
        RewardTask.load(write_task(tmp_path, mutate))


def test_a_zero_heading_loss_and_drift_delta_are_allowed(tmp_path):
    t = RewardTask.load(write_task(tmp_path, lambda r: (r["heading"].update(loss=0.0), r["drift"].update(delta=0.0))))
    assert t.heading_loss == 0.0 and t.drift.delta == 0.0


@pytest.mark.parametrize("section", sorted(OPTIONAL_LOSSES))
def test_every_optional_loss_is_read_computed_reported_and_written_back(tmp_path, section):
    """Registering a loss in OPTIONAL_LOSSES is all it takes: its section is validated, reaches
    compute()'s total and `info`, and survives as_dict() (a run's config.yaml), so no step of
    docs/extending.md's recipe can be forgotten silently."""
    cls = OPTIONAL_LOSSES[section]
    consts, at, by_hand = cls.EXAMPLE
    assert set(consts) == set(section_schema(section)) and cls.SIGNAL in StrideSignals.__dataclass_fields__
    t = RewardTask.load(write_task(tmp_path, lambda r: r.update({section: consts})))
    assert t.losses[section] == cls(**consts)
    s = signals(forward_velocity=0.05, **{cls.SIGNAL: at})
    with_loss, without = t.compute(s), RewardTask.for_terrain("ramp").compute(s)
    term = with_loss.losses[cls.TERM]
    assert term != 0.0 and term == pytest.approx(by_hand, rel=1e-12)
    assert with_loss.total == pytest.approx(without.total + term)
    assert with_loss.as_info()[f"reward_{cls.TERM}"] == term and without.as_info()[f"reward_{cls.TERM}"] == 0.0
    again = RewardTask.from_mapping(t.as_dict(), "config.yaml")
    assert again == t and again.compute(s).total == with_loss.total
    for key, (allowed, ok) in cls.LIMITS.items():      # a constant of the wrong sign is refused, naming it
        bad = dict(consts, **{key: -abs(consts[key]) - 1.0})
        with pytest.raises(TaskFileError, match=f"'{section}.{key}' must be"):
            RewardTask.load(write_task(tmp_path, lambda r: r.update({section: bad})))


def test_optional_losses_have_their_own_names_in_info():
    terms = [cls.TERM for cls in OPTIONAL_LOSSES.values()]
    assert len(set(terms)) == len(terms) and not set(terms) & set(BASE_TERMS)


def test_a_loss_registered_later_is_a_task_file_section_at_once(tmp_path, monkeypatch):
    from dataclasses import dataclass
    from typing import ClassVar

    from nermo_policy import reward

    @dataclass(frozen=True)
    class TiltLoss:
        k: float
        SIGNAL: ClassVar[str] = "tilt"
        TERM: ClassVar[str] = "L9"
        LIMITS: ClassVar[dict] = {"k": (">= 0", lambda v: v >= 0)}
        EXAMPLE: ClassVar[tuple] = ({"k": 2.0}, 0.1, -0.2)

        def __call__(self, tilt):
            return -self.k * tilt
    monkeypatch.setitem(reward.OPTIONAL_LOSSES, "posture", TiltLoss)
    t = RewardTask.load(write_task(tmp_path, lambda r: r.update(posture={"k": 2.0})))
    assert t.compute(signals(tilt=0.1)).as_info()["reward_L9"] == pytest.approx(-0.2)
