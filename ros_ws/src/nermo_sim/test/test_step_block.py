"""Simulation.step_block() is k step() calls, bit for bit, and only faster.

The Gymnasium env walks each stride through step_block(); the sim node steps tick by tick.
If these differ, what is trained is not what runs, so every output is compared exactly:
the IMU samples, their stamps and saturation flags, the roll rates, the final MuJoCo state,
and what happens on a bad target and on a divergence in the middle of a block.
"""
import mujoco
import numpy as np
import pytest

from nermo_sim import Simulation


def _pair(terrain="stairs:step_height=0.01", seed=3):
    return Simulation(terrain, seed=seed), Simulation(terrain, seed=seed)


def _by_step(sim, targets):
    """step() per row, as step_block() documents it: stop after a divergence."""
    rows = []
    for t in targets:
        r = sim.step(t)
        if r.diverged:
            return rows, True
        rows.append((r.imu.stamp, np.concatenate((r.imu.gyro, r.imu.accel)), r.imu.saturated, sim.data.qvel[3]))
    return rows, False


def _assert_same(rows, diverged, blk):
    assert blk.diverged == diverged
    assert blk.stamps.size == len(rows)
    if rows:
        stamps, imu, sat, roll = (np.array(v) for v in zip(*rows))
        np.testing.assert_array_equal(blk.stamps, stamps)
        np.testing.assert_array_equal(blk.imu, imu)
        np.testing.assert_array_equal(blk.saturated, sat)
        np.testing.assert_array_equal(blk.roll_rate, roll)


def _assert_same_state(a, b):
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    sa, sb = (np.empty(mujoco.mj_stateSize(s.model, spec)) for s in (a, b))
    mujoco.mj_getState(a.model, a.data, sa, spec)
    mujoco.mj_getState(b.model, b.data, sb, spec)
    np.testing.assert_array_equal(sa, sb)
    np.testing.assert_array_equal(a.joint_targets(), b.joint_targets())


@pytest.mark.parametrize("terrain", ["flat", "stairs:step_height=0.015", "spiral:step_height=0.015"])
def test_blocks_of_random_targets_give_the_same_stream_as_step(terrain):
    a, b = _pair(terrain)
    rng = np.random.default_rng(7)
    for k in (1, 80, 3, 120):                     # targets beyond the joint limits are clamped alike
        targets = a.standing_targets + rng.normal(0.0, 0.6, (k, a.standing_targets.size))
        rows, diverged = _by_step(a, targets)
        _assert_same(rows, diverged, b.step_block(targets))
        _assert_same_state(a, b)
    assert a.imu.saturation_count == b.imu.saturation_count


def test_a_divergence_in_the_middle_of_a_block_is_handled_as_step_handles_it():
    a, b = _pair()
    targets = a.standing_targets + np.random.default_rng(1).normal(0.0, 0.3, (20, a.standing_targets.size))

    def blow_up(m, d):              # a function of the state, so that both paths meet it alike
        if 1000.0735 < d.time < 1000.0745:
            d.qvel[8] = 1e12        # MuJoCo resets the data at the next step's check
    mujoco.set_mjcb_control(blow_up)
    try:
        rows, diverged = _by_step(a, targets)
        blk = b.step_block(targets)
    finally:
        mujoco.set_mjcb_control(None)
    assert diverged and len(rows) == 7            # the period containing t = 0.074 s
    _assert_same(rows, diverged, blk)
    assert a.divergence_count == b.divergence_count == 1
    assert b.last_divergence == a.last_divergence
    _assert_same_state(a, b)                      # both reset to the episode's start


def test_a_bad_target_raises_after_the_periods_before_it_as_step_does():
    a, b = _pair()
    targets = np.tile(a.standing_targets, (6, 1))
    targets[4, 2] = np.nan
    with pytest.raises(ValueError, match="non-finite servo target"):
        _by_step(a, targets)
    with pytest.raises(ValueError, match="non-finite servo target"):
        b.step_block(targets)
    _assert_same_state(a, b)                      # four periods run, the bad one not
    assert b.step_block(np.zeros((0, 13))).stamps.size == 0


@pytest.mark.parametrize("terrain", ["stairs:step_height=0.015", "spiral:step_height=0.015"])
def test_the_model_skips_island_discovery_and_that_changes_no_state(terrain):
    # nermo_sim.model disables MuJoCo's constraint islands for speed (one robot: one island);
    # MuJoCo's default (islands on) must give the same states bit for bit, or every result moved
    ours, default = _pair(terrain)
    island = int(mujoco.mjtDisableBit.mjDSBL_ISLAND)
    assert ours.model.opt.disableflags & island
    default.model.opt.disableflags &= ~island
    rng = np.random.default_rng(11)
    contacts = []
    for k in (80, 80, 120):                   # the robot flails, falls and lies on the steps
        targets = ours.standing_targets + rng.normal(0.0, 0.6, (k, ours.standing_targets.size))
        a, b = ours.step_block(targets), default.step_block(targets)
        np.testing.assert_array_equal(a.imu, b.imu)
        np.testing.assert_array_equal(a.roll_rate, b.roll_rate)
        _assert_same_state(ours, default)
        contacts.append(ours.data.ncon)
    assert min(contacts) > 0                  # the constraint solver had contacts to solve
