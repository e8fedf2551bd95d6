"""The demo's choice of policy: a shipped policy (policies/<name>/config.yaml) of the same terrain,
else of the same family, else none (the open-loop baseline, said so)."""
from pathlib import Path


def _ship(root: Path, name: str, terrain: str) -> Path:
    d = root / name
    d.mkdir(parents=True)
    (d / "config.yaml").write_text(f"terrain: '{terrain}'\nseed: 0\n")
    return d


def test_exact_terrain_first_then_family_then_none(tmp_path):
    from nermo_cli.commands.demo import shipped_policy
    assert shipped_policy("ramp:slope_deg=10", tmp_path / "absent")[0] is None
    _ship(tmp_path, "stairs10", "stairs:step_height=0.01")
    path, why = shipped_policy("ramp:slope_deg=10", tmp_path)
    assert path is None and "no shipped policy" in why
    ramp5 = _ship(tmp_path, "ramp5", "ramp:slope_deg=5")
    assert shipped_policy("ramp:slope_deg=10", tmp_path)[0] == ramp5
    ramp10 = _ship(tmp_path, "ramp10", "ramp:slope_deg=10")
    (tmp_path / "junk").mkdir()                      # a folder without config.yaml is ignored
    path, why = shipped_policy("ramp:slope_deg=10", tmp_path)
    assert path == ramp10 and "trained on ramp:slope_deg=10" in why
