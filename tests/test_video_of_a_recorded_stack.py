"""`./nermo video --bag` on a bag the stack recorded (real sim_node process, real rosbag2 file):
the ground truth and joint states of sim_node are read back, and the terrain from its /diagnostics."""
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.system
def test_a_bag_recorded_by_up_is_filmed_on_its_own_terrain(tmp_path):
    bag = tmp_path / "bag"
    up = subprocess.run([str(ROOT / "nermo"), "up", "--terrain", "stairs:step_height=0.01", "--nodes", "sim",
                         "--duration", "2", "--real-time-factor", "0", "--record", str(bag),
                         "--log-dir", str(tmp_path / "logs")], capture_output=True, text=True, timeout=120)
    assert up.returncode == 0, up.stdout + up.stderr
    gif = tmp_path / "bag.gif"
    video = subprocess.run([str(ROOT / "nermo"), "video", "--bag", str(bag), "--out", str(gif), "--size", "64x48",
                            "--fps", "5"], capture_output=True, text=True, timeout=120)
    assert video.returncode == 0, video.stdout + video.stderr
    assert "2.0 s of ground truth (200 poses)" in video.stdout and "on stairs:step_height=0.01" in video.stdout
    assert f"wrote {gif} (10 frames at 5 fps" in video.stdout
    from PIL import Image
    with Image.open(gif) as g:      # (Pillow merges identical frames of the standing robot: count the time)
        played = 0
        for k in range(g.n_frames):
            g.seek(k)
            played += g.info["duration"]
        assert g.size == (64, 48) and played == 9 * 200 + 2000      # 2 s at 5 fps, the last frame held 2 s
