"""The robot description loader (nermo_sim.robot): errors name the file loaded and what is missing."""
import pytest

from nermo_sim.robot import DESCRIPTION_FILE, DescriptionError, load_description


def _variant(tmp_path, name, old, new):
    text = DESCRIPTION_FILE.read_text()
    assert text.count(old) == 1
    path = tmp_path / name
    path.write_text(text.replace(old, new))
    return path


def test_a_leg_without_a_knee_is_one_clear_error_naming_the_file(tmp_path):
    path = _variant(tmp_path, "no_knee.yaml", "  - {name: lf_knee,    leg: LF, kind: knee, range: [0.0, 2.6]}\n", "")
    with pytest.raises(DescriptionError) as e:
        load_description(str(path)).leg_joints("LF")      # was a bare StopIteration
    msg = str(e.value)
    assert str(path) in msg and "leg 'LF' has no knee joint" in msg and "kind: knee" in msg and "\n" not in msg


def test_a_missing_key_names_the_file_actually_loaded(tmp_path):
    path = _variant(tmp_path, "no_shank.yaml", "  shank_length: 0.040\n", "")
    with pytest.raises(DescriptionError, match="missing key 'leg.shank_length'") as e:
        load_description(str(path))
    assert str(path) in str(e.value) and str(DESCRIPTION_FILE) not in str(e.value)


def test_the_shipped_description_has_every_leg():
    d = load_description()
    assert [d.leg_joints(leg) for leg in ("LF", "RF", "LH", "RH")] == [
        ("lf_hip", "lf_knee"), ("rf_hip", "rf_knee"), ("lh_hip", "lh_knee"), ("rh_hip", "rh_knee")]
