"""The stack through the serial bridge: robot_emulator (lockstep, the simulation behind a pty)
+ serial_bridge in place of sim_node, the other nodes untouched (`./nermo up --via-bridge`).

1. The demo episode (ramp:slope_deg=10, start drawn from seed 0, open-loop baseline through
   policy_node) gives the same outcome through the bridge as through sim_node: same success,
   same stride count within 2, distance within 5 %. What differs: sim_node (real_time_factor
   1) applies a command at the first sim step after it arrives and the decoder misses ~0.5 % of
   its ticks on this loaded machine (a target held 20 ms), whereas the lockstep emulator steps
   exactly once per command; servo targets cross the wire in 0.01 deg. Contact with the
   ramp's wall amplifies such differences: from the start zone's centre the open-loop trot is
   marginal (the in-process env itself gets 1.97 m in 60 strides) and the two paths can end
   1 m apart there, which is why the comparison uses the demo's start.
2. Faults: 5 % of the robot's frames with a bad CRC; the stack keeps walking (the bridge
   drops and counts them, the emulator's lockstep timeout keeps the clock going when both
   frames of a step are lost)."""
import json
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _up(tmp_path, name, *extra, timeout=240):
    summary = tmp_path / f"{name}.json"
    r = subprocess.run([str(ROOT / "nermo"), "up", "--log-dir", str(tmp_path / name), "--summary-json", str(summary), *extra],
                       capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stdout + r.stderr
    return json.loads(summary.read_text()), r.stdout


@pytest.mark.system
def test_demo_episode_through_the_bridge_has_the_same_outcome_as_through_sim_node(tmp_path):
    common = ["--terrain", "ramp:slope_deg=10", "--start-mode", "random", "--seed", "0"]
    bridge, out_b = _up(tmp_path, "bridge", *common, "--via-bridge", "--real-time-factor", "0")
    sim, out_s = _up(tmp_path, "sim", *common, "--real-time-factor", "1")
    b, s = bridge["outcome"], sim["outcome"]
    print(f"bridge: {b}\nsim_node: {s}")
    assert b["reason"] in ("success", "max_strides", "fall", "off_line")
    assert b["success"] == s["success"], out_b + out_s
    assert abs(b["strides"] - s["strides"]) <= 2
    assert abs(b["progress"] - s["progress"]) <= 0.05 * max(s["progress"], 0.5), (b, s)
    # the lockstep path keeps every decoder tick (the clock only advances when a command is in)
    assert bridge["timing"]["monitor_lost_odom"] == 0, "the episode monitor fell behind: the tick ratio undercounts"
    assert bridge["timing"]["decoder_tick_ratio"] == pytest.approx(1.0, abs=0.002)


@pytest.mark.system
def test_stack_keeps_walking_while_5_percent_of_frames_are_corrupted(tmp_path):
    from nermo_cli.bag_recorder import read_bag
    res, out = _up(tmp_path, "faults", "--via-bridge", "--real-time-factor", "0", "--terrain", "flat",
                   "--corrupt-rate", "0.05", "--max-strides", "12", "--record", str(tmp_path / "bag"))
    o = res["outcome"]
    assert o["strides"] == 12 and o["reason"] == "max_strides", out
    assert o["progress"] > 0.5, o                           # ~8 cm per stride of open-loop trot
    link = None
    for topic, _, _, msg in read_bag(tmp_path / "bag"):
        if topic == "/diagnostics":
            for st in msg.status:
                if st.name == "serial_bridge: link":
                    link = {kv.key: kv.value for kv in st.values}
    assert link is not None, "no serial_bridge link diagnostics recorded"
    frames, bad = int(link["rx_frames"]), int(link["rx_bad_crc"])
    assert frames > 1000 and 0.02 < bad / (frames + bad) < 0.09, link
    emu = (tmp_path / "faults" / "emulator.log").read_text()
    stats = json.loads(emu.strip().splitlines()[-1].split("robot_emulator: ", 1)[1])
    assert stats["faults"]["corrupted"] > 0 and stats["steps"] > 900
