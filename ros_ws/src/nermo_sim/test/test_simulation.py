"""Simulation core: model, standing, open-loop trot, servo tracking, divergence, inputs."""
import math

import numpy as np
import pytest

from nermo_sim import Simulation
from nermo_sim.robot import load_description


def open_loop_trot(sim, f=1.25, amp=0.5, lift=0.4, strides=8):
    """Hand-made trot: hip sweep +-amp around standing, knee lift in swing, diagonal pairs in phase."""
    names = list(sim.joint_names)
    legs = {"lf": 0.0, "rh": 0.0, "rf": math.pi, "lh": math.pi}
    hips = {k: names.index(f"{k}_hip") for k in legs}
    knees = {k: names.index(f"{k}_knee") for k in legs}
    n = int(round(strides / f / sim.CONTROL_DT))
    xs, max_tilt = [], 0.0
    for k in range(n):
        tg = sim.standing_targets.copy()
        a0 = 2 * math.pi * f * k * sim.CONTROL_DT
        for leg, ph in legs.items():
            tg[hips[leg]] += amp * math.sin(a0 + ph)
            tg[knees[leg]] += lift * max(0.0, math.cos(a0 + ph))
        sim.step(tg)
        xs.append(sim.base_position())
        max_tilt = max(max_tilt, *np.abs(sim.base_roll_pitch_yaw()[:2]))
    return np.array(xs), max_tilt, int(round(1 / f / sim.CONTROL_DT))


def test_model_matches_the_description():
    sim = Simulation("flat")
    d = load_description()
    assert sim.model.opt.timestep == 0.002 and sim.CONTROL_DT == 0.01
    assert sim.model.nu == 13 and tuple(sim.joint_names) == d.joint_names
    mass = sim.model.body_subtreemass[sim.base_body_id]
    assert 0.19 <= mass <= 0.25
    # standing: trunk level at the standing height, feet on the ground
    pos = sim.base_position()
    assert pos[2] == pytest.approx(sim.stand_height, abs=0.004)
    assert np.abs(sim.base_roll_pitch_yaw()[:2]).max() < 0.02
    assert np.allclose(sim.foot_positions()[:, 2], d.raw["leg"]["foot_radius"], atol=0.003)
    assert np.allclose(sim.joint_positions(), sim.standing_targets, atol=0.03)


def test_holds_standing_pose_without_commands():
    sim = Simulation("flat", seed=0)
    p0 = sim.base_position()
    for _ in range(200):
        sim.step()
    assert np.linalg.norm(sim.base_position() - p0) < 0.005
    assert sim.time == pytest.approx(2.0)


def test_open_loop_trot_walks_forward_on_flat_ground():
    sim = Simulation("flat", seed=0)
    xs, tilt, per = open_loop_trot(sim, strides=8)
    per_stride = (xs[-1, 0] - xs[per, 0]) / 7
    assert per_stride > 0.05, f"only {per_stride * 100:.1f} cm per stride"
    assert tilt < 0.6                                   # no fall
    assert abs(xs[-1, 1]) < 0.15                        # roughly straight
    backwards = Simulation("flat", seed=0)
    xs_b, _, _ = open_loop_trot(backwards, amp=-0.5)    # reversed sweep goes the other way
    assert xs_b[-1, 0] < xs[-1, 0] - 0.3


def test_servo_tracks_a_commanded_sine():
    sim = Simulation("flat", seed=0)
    i = list(sim.joint_names).index("lf_hip")
    q0 = sim.standing_targets[i]
    f, amp = 1.0, 0.3
    cmd, meas = [], []
    for k in range(300):
        t = (k + 1) * sim.CONTROL_DT
        tg = sim.standing_targets.copy()
        tg[i] = q0 + amp * math.sin(2 * math.pi * f * t)
        sim.step(tg)
        cmd.append(tg[i])
        meas.append(sim.joint_positions()[i])
    cmd, meas = np.array(cmd[100:]), np.array(meas[100:])
    t = np.arange(100, 300) * sim.CONTROL_DT
    basis = np.stack([np.sin(2 * math.pi * f * t), np.cos(2 * math.pi * f * t), np.ones_like(t)], 1)
    (s, c, _), *_ = np.linalg.lstsq(basis, meas, rcond=None)
    gain, lag = math.hypot(s, c) / amp, -math.atan2(c, s)
    assert 0.9 < gain < 1.1
    assert 0 <= lag < math.radians(15)
    assert np.sqrt(np.mean((cmd - meas) ** 2)) < 0.05


def test_servo_speed_is_limited_to_no_load_speed():
    sim = Simulation("flat", seed=0)
    i = list(sim.joint_names).index("lf_hip")
    tg = sim.standing_targets.copy()
    tg[i] = sim.upper[i]                                # a 1.8 rad jump
    speeds = []
    for _ in range(30):
        sim.step(tg)
        speeds.append(abs(sim.joint_velocities()[i]))
    assert 5.0 < max(speeds) <= 10.5


def test_targets_by_name_clamped_and_rejected():
    sim = Simulation("flat")
    sim.step({"lf_knee": 99.0})
    assert sim.joint_targets()[1] == pytest.approx(sim.upper[1])
    assert sim.joint_targets()[0] == pytest.approx(sim.standing_targets[0])   # missing names keep their target
    with pytest.raises(KeyError, match="unknown joint 'lf_elbow'; joints are lf_hip"):
        sim.step({"lf_elbow": 0.1})
    with pytest.raises(ValueError, match="non-finite servo target for rf_hip"):
        sim.step({"rf_hip": float("nan")})
    assert np.isfinite(sim.joint_targets()).all()


def test_divergence_is_detected_reset_and_counted(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)             # MuJoCo writes its warning to MUJOCO_LOG.TXT in the cwd
    sim = Simulation("flat", seed=0)
    for _ in range(10):
        sim.step()
    sim.data.qvel[:] = 1e12
    res = sim.step()
    assert res.diverged and sim.divergence_count == 1 and "diverged" in sim.last_divergence
    assert np.isfinite(sim.base_position()).all() and sim.time < 0.02
    assert abs(sim.base_position()[2] - sim.stand_height) < 0.01
    sim.data.qpos[2] = float("nan")
    assert sim.step().diverged and sim.divergence_count == 2
    assert not sim.step().diverged


def test_reset_to_a_start_pose_and_on_stairs():
    sim = Simulation("stairs:step_height=0.015", seed=0)
    sim.reset(start=(0.1, -0.05, 0.3))
    p = sim.base_position()
    assert p[:2] == pytest.approx([0.1, -0.05], abs=0.01) and sim.base_yaw() == pytest.approx(0.3, abs=0.02)
    assert sim.time == 0.0


def test_bad_targets_raise_before_any_target_is_written():
    sim = Simulation("flat")
    before = sim.joint_targets()
    with pytest.raises(KeyError, match=r"unknown joint 'lf_elbow'; joints are lf_hip, lf_knee, .*tail_yaw"):
        sim.set_targets({"lf_hip": 0.3, "lf_knee": 99.0, "lf_elbow": 0.1})
    assert np.array_equal(sim.joint_targets(), before)          # lf_hip and lf_knee untouched
    with pytest.raises(KeyError, match="unknown joints 'a', 'b'"):
        sim.step({"a": 0.0, "b": 0.0})
    for bad, got in (([0.1], "1 values"), (np.zeros(12), "12 values"), (0.5, "a scalar")):
        with pytest.raises(ValueError, match=f"servo targets need 13 values in joint order .*got {got}"):
            sim.set_targets(bad)
        assert np.array_equal(sim.joint_targets(), before)
    sim.set_targets(list(before + 0.01))                        # 13 values in joint order still work
    assert np.allclose(sim.joint_targets(), np.clip(before + 0.01, sim.lower, sim.upper))


@pytest.mark.parametrize("start", [(float("nan"), 0.0, 0.0), (0.0, float("inf"), 0.0), (0.0, 0.0, float("-inf"))])
def test_a_non_finite_start_is_refused_and_changes_nothing(start):
    sim = Simulation("flat", seed=0)
    for _ in range(20):
        sim.step()
    t, pos, episode = sim.time, sim.base_position(), sim.episode
    with pytest.raises(ValueError,
                       match=r"start pose must be finite numbers \(x \[m\], y \[m\], yaw \[rad\]\), got .*(nan|inf)"):
        sim.reset(start=start, seed=1)
    assert sim.time == t and np.array_equal(sim.base_position(), pos) and sim.episode == episode


def test_imu_sample_is_the_state_one_physics_step_before_its_stamp():
    """Documented, kept (docs/simulation.md, "IMU timing"): sensordata after mj_step describes
    the state at the step's start, so the sample stamped t is the reading at t - 2 ms."""
    import mujoco
    from nermo_sim.imu import ImuConfig
    sim = Simulation("flat", seed=0, imu=ImuConfig.ideal())   # no DLPF, noise or errors: the raw reading
    hip = sim.standing_targets.copy()
    hip[0] += 0.6                                              # a moving, accelerating body
    for _ in range(3):
        sim.step(hip)
    probe = mujoco.MjData(sim.model)
    mujoco.mj_copyData(probe, sim.model, sim.data)
    probe.ctrl[:] = sim.clamp_targets(hip)[0]
    for _ in range(Simulation.SUBSTEPS - 1):
        mujoco.mj_step(sim.model, probe)
    mujoco.mj_forward(sim.model, probe)
    at_t_minus_2ms = probe.sensordata.copy()
    res = sim.step(hip)
    assert res.imu.stamp == pytest.approx(probe.time + Simulation.PHYSICS_DT - 1000.0)
    mujoco.mj_forward(sim.model, sim.data)
    at_t = sim.data.sensordata.copy()
    y = np.concatenate([res.imu.gyro, res.imu.accel])
    assert np.allclose(y, at_t_minus_2ms, rtol=1e-12, atol=1e-12)
    assert not np.allclose(y, at_t, rtol=1e-3, atol=1e-3)


def _leg_geometry_in_model(pose, qfree=(0.3, -0.2, 0.25, 0.9, 0.1, -0.3, 0.2)):
    """Put a joint pose {name: rad} into the generated MuJoCo model (free joint at an arbitrary
    pose, every other joint 0 unless given), run mj_kinematics and return, per leg in LEG_ORDER,
    the foot site and the knee (shank body origin) relative to the hip joint's anchor (thigh body
    origin), in the base frame [m]."""
    import mujoco
    from nermo_sim.model import build_mjcf
    from nermo_sim.robot import LEG_ORDER
    model = mujoco.MjModel.from_xml_string(build_mjcf("flat"))
    data = mujoco.MjData(model)
    q = np.array(qfree, float)
    q[3:] /= np.linalg.norm(q[3:])
    data.qpos[:7] = q
    for name, value in pose.items():
        data.qpos[model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)]] = value
    mujoco.mj_kinematics(model, data)
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base_link")
    rot = data.xmat[base].reshape(3, 3)                    # base -> world
    feet, knees = [], []
    for leg in LEG_ORDER:
        n = leg.lower()
        hip = data.xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{n}_thigh")]
        knee = data.xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{n}_shank")]
        foot = data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{n}_foot")]
        feet.append(rot.T @ (foot - hip))
        knees.append(rot.T @ (knee - hip))
    return np.array(feet), np.array(knees)


def test_leg_ik_puts_the_models_foot_at_the_commanded_polar_target():
    """LegKinematics.inverse agrees with the MuJoCo model itself (not with its own FK): for foot
    targets (r, psi) across the workspace, the (hip, knee) it returns, set into the generated
    model, put each foot site at distance r from its hip anchor, in the leg's sagittal (x-z)
    plane of the base frame, at angle psi from the downward vertical (positive forward), with
    the knee behind the hip-foot line (docs/decoder.md). Catches e.g. thigh/shank lengths
    swapped in the IK (the knee angle is symmetric in them, the hip angle is not)."""
    from nermo_sim.kinematics import LegKinematics
    from nermo_sim.robot import LEG_ORDER
    d = load_description()
    kin = LegKinematics(d)
    radii = [0.028, 0.040, 0.052, 0.064, 0.072]           # inside the annulus [5 mm, 75 mm]
    angles = [-0.7, -0.35, 0.0, 0.3, 0.8]
    targets = [(r, p) for r in radii for p in angles]
    hip_lo, hip_hi = d.joint("lf_hip").lower, d.joint("lf_hip").upper
    knee_lo, knee_hi = d.joint("lf_knee").lower, d.joint("lf_knee").upper
    for k in range(len(targets)):
        # a different target on every leg at once (leg i gets target k + 7 i)
        r_cmd = np.array([targets[(k + 7 * i) % len(targets)][0] for i in range(4)])
        psi_cmd = np.array([targets[(k + 7 * i) % len(targets)][1] for i in range(4)])
        q1, q2 = kin.inverse(r_cmd, psi_cmd)
        assert np.all((hip_lo <= q1) & (q1 <= hip_hi)) and np.all((knee_lo <= q2) & (q2 <= knee_hi))
        pose = {}
        for i, leg in enumerate(LEG_ORDER):
            hip, knee = d.leg_joints(leg)
            pose[hip], pose[knee] = float(q1[i]), float(q2[i])
        feet, knees = _leg_geometry_in_model(pose)
        x, y, z = feet.T
        assert np.allclose(y, 0.0, atol=1e-9)                                   # sagittal plane
        # the polar target as a point: r from the hip, psi from the downward vertical, + forward (+x)
        assert np.allclose(x, r_cmd * np.sin(psi_cmd), atol=1e-6, rtol=0)
        assert np.allclose(z, -r_cmd * np.cos(psi_cmd), atol=1e-6, rtol=0)
        # knee behind the hip-foot line: the cross product foot x knee (x-z plane) is negative
        cross = x * knees[:, 2] - z * knees[:, 0]
        assert np.all(cross < -1e-6)


def test_standing_pose_puts_every_foot_under_its_hip_in_the_model():
    """standing_pose() in the MuJoCo model: every foot site straight below its hip anchor
    (x and y equal in the base frame: psi0 = 0) at the neutral radius of robot.yaml."""
    from nermo_sim.kinematics import standing_pose
    d = load_description()
    r0 = d.raw["leg"]["neutral_radius"]
    feet, knees = _leg_geometry_in_model(standing_pose(d))
    assert np.allclose(feet[:, :2], 0.0, atol=1e-6)
    assert np.allclose(feet[:, 2], -r0, atol=1e-6)
    assert np.all(knees[:, 0] < -1e-3)                    # knees behind the vertical hip-foot line
