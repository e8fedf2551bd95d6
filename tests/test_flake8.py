"""flake8 over the code outside the four packages (the CLI in tools/, these tests), with the
repository's settings; each package's own test/test_flake8.py covers that package. The last
test shows the settings bite: what they are meant to reject, they reject."""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def flake8(*paths, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "flake8", "--config", str(ROOT / ".flake8"), *map(str, paths)],
                          capture_output=True, text=True, cwd=cwd)


def test_flake8_on_the_cli_and_the_system_tests():
    r = flake8(ROOT / "tools", ROOT / "tests", ROOT / "conftest.py")
    assert r.returncode == 0 and not r.stdout, f"flake8 findings:\n{r.stdout}{r.stderr}"


def test_the_settings_reject_unused_imports_long_lines_and_two_statements_on_a_line(tmp_path):
    ok = tmp_path / "ok.py"
    ok.write_text('X = "' + "x" * (127 - len('X = ""')) + '"\n')            # 127 columns: allowed
    bad = tmp_path / "bad.py"
    bad.write_text('import os\nX = "' + "x" * (128 - len('X = ""')) + '"\nY = 1; Z = 2\n')
    assert flake8(ok, cwd=tmp_path).stdout == ""
    found = flake8(bad, cwd=tmp_path).stdout
    assert all(code in found for code in ("F401", "E501", "E702")), found
