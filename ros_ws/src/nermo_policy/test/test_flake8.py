"""flake8 over this package with the repository's settings (.flake8), as ROS 2 packages
carry a test_flake8 (ours runs plain flake8, pinned in requirements/python.txt)."""
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1]
ROOT = PACKAGE.parents[2]


def test_flake8():
    r = subprocess.run([sys.executable, "-m", "flake8", "--config", str(ROOT / ".flake8"), str(PACKAGE)],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and not r.stdout, f"flake8 findings in {PACKAGE.name}:\n{r.stdout}{r.stderr}"
