"""Simulator benchmark: Simulation.step against a bare mujoco.mj_step loop on the same model,
and sim_node's achieved real-time factor and IMU period jitter at real_time_factor 1.0 and 0.

    ./nermo bench sim [--quick]        (or python -m nermo_cli.benchmarks.sim)

Targets (issue 3): Simulation / bare >= 0.8. Figures are printed, not asserted.
"""
from __future__ import annotations

import math
import subprocess
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[3]


def _trot_targets(sim, n, f=1.25, amp=0.5, lift=0.4):
    names = list(sim.joint_names)
    legs = {"lf": 0.0, "rh": 0.0, "rf": math.pi, "lh": math.pi}
    out = np.repeat(sim.standing_targets[None], n, 0)
    t = np.arange(n) * sim.CONTROL_DT
    for leg, ph in legs.items():
        a = 2 * math.pi * f * t + ph
        out[:, names.index(f"{leg}_hip")] += amp * np.sin(a)
        out[:, names.index(f"{leg}_knee")] += lift * np.maximum(0.0, np.cos(a))
    return out


def bench_core(terrain: str = "flat", control_steps: int = 3000, repeats: int = 5) -> dict:
    """Physics steps per second: Simulation.step vs bare mj_step, standing and trotting, same model and state."""
    import mujoco
    from nermo_sim import Simulation

    sim = Simulation(terrain, seed=0)
    m, d = sim.model, sim.data
    targets = _trot_targets(sim, control_steps)
    n_sub = sim.SUBSTEPS
    res = {}
    for mode in ("standing", "trot"):
        best_sim, best_bare = math.inf, math.inf
        cpu_sim, cpu_bare = math.inf, math.inf     # thread CPU time too: less hit by a loaded machine
        for _ in range(repeats):
            sim.reset(seed=0)
            c0 = time.thread_time()
            t0 = time.perf_counter()
            if mode == "standing":
                for _ in range(control_steps):
                    sim.step()
            else:
                for k in range(control_steps):
                    sim.step(targets[k])
            best_sim = min(best_sim, time.perf_counter() - t0)
            cpu_sim = min(cpu_sim, time.thread_time() - c0)
            sim.reset(seed=0)
            c0 = time.thread_time()
            t0 = time.perf_counter()
            if mode == "standing":
                for _ in range(control_steps * n_sub):
                    mujoco.mj_step(m, d)
            else:
                ctrl = d.ctrl
                for k in range(control_steps):
                    ctrl[:] = targets[k]
                    for _ in range(n_sub):
                        mujoco.mj_step(m, d)
            best_bare = min(best_bare, time.perf_counter() - t0)
            cpu_bare = min(cpu_bare, time.thread_time() - c0)
        steps = control_steps * n_sub
        res[mode] = {"sim_steps_per_s": steps / best_sim, "bare_steps_per_s": steps / best_bare,
                     "ratio": best_bare / best_sim,
                     "overhead_us_per_control_step": (best_sim - best_bare) / control_steps * 1e6,
                     "cpu_ratio": cpu_bare / cpu_sim,
                     "cpu_overhead_us_per_control_step": (cpu_sim - cpu_bare) / control_steps * 1e6}
    return res


def bench_node(rtf: float, sim_seconds: float) -> dict:
    """Run sim_node in its own process; time the arrival of /imu/data_raw in this one."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu

    import nermo_topics

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("sim_bench", context=ctx)
    arrivals = []
    node.create_subscription(Imu, nermo_topics.IMU,
                             lambda msg: arrivals.append((time.monotonic(),
                                                          msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)),
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    proc = subprocess.Popen([str(ROOT / "nermo"), "run", "nermo_sim", "sim_node", "--ros-args",
                             "-p", f"real_time_factor:={float(rtf)}", "-p", f"duration:={float(sim_seconds)}",
                             "-p", "wait_for_nodes:=[sim_bench]"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60 + sim_seconds * 2
        while proc.poll() is None and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.01)
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(10)
        node.destroy_node()
        ctx.try_shutdown()
    if len(arrivals) < 10:
        return {"messages": len(arrivals)}
    w = np.array([a[0] for a in arrivals])
    s = np.array([a[1] for a in arrivals])
    periods = np.diff(w)
    out = {"messages": len(arrivals), "expected": int(round(sim_seconds / 0.01)),
           "achieved_rtf": (s[-1] - s[0]) / (w[-1] - w[0]),
           "period_mean_ms": periods.mean() * 1e3, "period_std_ms": periods.std() * 1e3,
           "period_p99_ms": float(np.percentile(periods, 99)) * 1e3, "period_max_ms": periods.max() * 1e3}
    if rtf > 0:
        out["jitter_rms_ms"] = float(np.sqrt(np.mean((periods - 0.01 / rtf) ** 2))) * 1e3
    return out


def run(quick: bool = False) -> int:
    print("== sim: Simulation.step vs bare mujoco.mj_step (same model, same state, one core) ==")
    for terrain in (["flat"] if quick else ["flat", "stairs:step_height=0.015", "spiral"]):
        r = bench_core(terrain, control_steps=1000 if quick else 3000, repeats=3 if quick else 5)
        for mode, v in r.items():
            print(f"  {terrain:26s} {mode:9s} Simulation {v['sim_steps_per_s']:8.0f} steps/s"
                  f"   bare {v['bare_steps_per_s']:8.0f} steps/s"
                  f"   ratio {v['ratio']:.3f} (target >= 0.8)"
                  f"   overhead {v['overhead_us_per_control_step']:.1f} us/control step"
                  f"   [CPU time: ratio {v['cpu_ratio']:.3f}, overhead {v['cpu_overhead_us_per_control_step']:.1f} us]")
    print("== sim: sim_node over DDS (arrival of /imu/data_raw in another process) ==")
    for rtf, secs in ((1.0, 5.0 if quick else 10.0), (0.0, 10.0 if quick else 30.0)):
        v = bench_node(rtf, secs)
        if "achieved_rtf" not in v:
            print(f"  real_time_factor {rtf:g}: only {v['messages']} messages arrived")
            continue
        line = (f"  real_time_factor {rtf:g}: achieved {v['achieved_rtf']:.3f}   {v['messages']}/{v['expected']} IMU messages"
                f"   period mean {v['period_mean_ms']:.3f} ms std {v['period_std_ms']:.3f} ms"
                f" p99 {v['period_p99_ms']:.3f} ms max {v['period_max_ms']:.2f} ms")
        if "jitter_rms_ms" in v:
            line += f"   jitter rms {v['jitter_rms_ms']:.3f} ms"
        print(line)
    return 0


if __name__ == "__main__":
    from nermo_cli.benchmarks import script_args
    raise SystemExit(run(quick=script_args("sim", __doc__).quick))
