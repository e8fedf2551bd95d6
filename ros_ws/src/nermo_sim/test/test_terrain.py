"""Terrain spec parsing and the geometry of the built MuJoCo model, measured by ray casts."""
import math

import mujoco
import numpy as np
import pytest

from nermo_sim.model import build_mjcf
from nermo_sim.terrain import Terrain, TerrainSpecError, parse_terrain


@pytest.mark.parametrize("spec, words", [
    ("hills", ["unknown terrain 'hills'", "flat", "ramp", "stairs", "spiral"]),
    ("ramp:slope=5", ["no key 'slope'", "slope_deg"]),
    ("ramp:slope_deg=12", ["out of range [5, 10]"]),
    ("ramp:slope_deg=abc", ["not a number"]),
    ("ramp:slope_deg=nan", ["out of range"]),
    ("ramp", ["needs slope_deg"]),
    ("stairs:step_height=0.02", ["out of range [0.005, 0.015]"]),
    ("stairs:step_height=0.01,steps=2.5", ["must be an integer"]),
    ("stairs:step_height", ["expected key=value"]),
    ("", ["empty terrain spec"]),
])
def test_bad_specs_raise_one_clear_error(spec, words):
    with pytest.raises(TerrainSpecError) as e:
        parse_terrain(spec)
    msg = str(e.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg


def test_good_specs_and_defaults():
    s = parse_terrain(" stairs:step_height=0.01, tread=0.15 ")
    assert s.name == "stairs" and s["step_height"] == 0.01 and s["tread"] == 0.15 and s["steps"] == 5
    assert parse_terrain("spiral")["step_height"] == 0.015
    assert parse_terrain(str(s)) == s          # round trip
    assert parse_terrain("flat").params == {}


def _model(spec):
    t = Terrain(spec)
    m = mujoco.MjModel.from_xml_string(build_mjcf(t))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    robot = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "base_link")
    m.body_pos[robot] = (0, 0, -5)          # robot out of the rays' way
    mujoco.mj_forward(m, d)
    return t, m, d


def _ray_height(m, d, x, y):
    gid = np.zeros(1, np.int32)
    dist = mujoco.mj_ray(m, d, np.array([x, y, 2.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, gid)
    assert dist >= 0, (x, y)
    return 2.0 - dist


@pytest.mark.parametrize("slope", [5.0, 7.5, 10.0])
def test_ramp_slope_measured_by_ray_casts(slope):
    t, m, d = _model(f"ramp:slope_deg={slope}")
    x0, x1, x2, x3, h, _ = t._ramp
    assert x0 >= t.start_zone["size"][0] / 2 + 0.45            # feature ~0.5 m ahead of the zone
    for (xa, xb), sign in (((x0 + 0.05, x1 - 0.05), 1), ((x2 + 0.05, x3 - 0.05), -1)):
        za, zb = _ray_height(m, d, xa, 0.03), _ray_height(m, d, xb, -0.03)
        assert math.degrees(math.atan2(sign * (zb - za), xb - xa)) == pytest.approx(slope, abs=1e-6)
    assert _ray_height(m, d, 0.5 * (x1 + x2), 0.0) == pytest.approx(h, abs=1e-9)
    assert _ray_height(m, d, x3 + 0.3, 0.0) == pytest.approx(0.0, abs=1e-9)
    assert t.length - t.start_x >= 3.5


@pytest.mark.parametrize("height", [0.005, 0.01, 0.015])
def test_stair_step_heights_measured_by_ray_casts(height):
    t, m, d = _model(f"stairs:step_height={height}")
    x0, H, T, n, L = t._stairs
    xs = [x0 - 0.05] + [x0 + (i + 0.5) * T for i in range(n)] + [x0 + n * T + L / 2] \
        + [x0 + n * T + L + (i + 0.5) * T for i in range(n)] + [x0 + 2 * n * T + L + 0.1]
    z = np.array([_ray_height(m, d, x, 0.02) for x in xs])
    steps = np.diff(z)
    assert np.allclose(steps[: n + 1], height, atol=1e-9)
    assert np.allclose(steps[n + 1:], -height, atol=1e-9)
    for x, zz in zip(xs, z):
        assert t.height_at(x, 0.02) == pytest.approx(zz, abs=1e-9)


def test_spiral_turns_and_climbs_to_a_platform():
    t, m, d = _model("spiral")
    x0, R, T, n, W, Lp, H = t._spiral
    assert H == 0.015
    heights = []
    for i in range(n):
        phi = (i + 0.5) * T / R
        x, y = x0 + R * math.sin(phi), R - R * math.cos(phi)
        heights.append(_ray_height(m, d, x, y))
        assert t.height_at(x, y) == pytest.approx(heights[-1], abs=1e-9)
        assert t.progress((x, y)) == pytest.approx(x0 + (i + 0.5) * T, abs=1e-9)
        assert abs(t.lateral_offset((x, y))) < 1e-9
        assert not t.on_goal((x, y))
    assert np.allclose(np.diff(heights), H, atol=1e-9)
    ex, ey, tx, ty = t._platform
    p = (ex + tx * Lp / 2, ey + ty * Lp / 2)
    assert _ray_height(m, d, *p) == pytest.approx((n + 1) * H, abs=1e-9)
    assert t.on_goal(p)
    assert t.progress(p) >= 3.0                                  # the platform is 3 m of progress away
    assert n * T / R > math.pi                                   # turns continuously, past a half turn
    # a point 5 cm towards the centre of the helix is 5 cm to the left
    phi = 2.0
    assert t.lateral_offset((x0 + (R - 0.05) * math.sin(phi), R - (R - 0.05) * math.cos(phi))) == pytest.approx(0.05)


@pytest.mark.parametrize("spec", ["flat", "ramp:slope_deg=5", "stairs:step_height=0.01"])
def test_only_the_spiral_has_a_platform_to_be_on(spec):
    # a straight course's goal is progress (the task's success_progress), not a place
    with pytest.raises(ValueError, match=r"has no top platform; only spiral courses end on one"):
        Terrain(spec).on_goal((5.0, 0.0))


@pytest.mark.parametrize("spec", ["stairs:step_height=0.015,tread=0.1", "spiral:step_height=0.015"])
def test_the_flight_up_names_where_the_built_surface_rises(spec):
    t, m, d = _model(spec)
    first, tread, steps = t.flight_up()
    assert (tread, steps) == (0.10, 5 if t.name == "stairs" else 24)

    def on_path(s, lateral=0.0):      # the point s metres of progress in, `lateral` to the left
        if t.name == "stairs" or s <= t.center[0] - t.start_x:
            return t.start_x + s, lateral
        x0, R = t.center
        phi, r = (s - (x0 - t.start_x)) / R, R - lateral
        return x0 + r * math.sin(phi), R - r * math.cos(phi)
    H = t.spec["step_height"]
    for k in range(steps + 1):                              # each riser, the landing's or platform's last
        riser = first + k * tread
        for lateral in (-0.12, 0.0, 0.12):
            assert _ray_height(m, d, *on_path(riser - 2e-3, lateral)) == pytest.approx(k * H, abs=1e-9)
            assert _ray_height(m, d, *on_path(riser + 2e-3, lateral)) == pytest.approx((k + 1) * H, abs=1e-9)
    assert Terrain("ramp:slope_deg=5").flight_up() is None and Terrain("flat").flight_up() is None


def test_tread_at_is_the_riser_spacing_the_built_steps_have_along_each_line():
    # walk a line `lateral` off the centre line over the built steps (ray casts every 0.5 mm of
    # arc) and measure the spacing of the height jumps: inside the turn the treads are shorter
    t, m, d = _model("spiral:step_height=0.015")
    x0, R = t.center
    first, tread, steps = t.flight_up()
    for lateral in (-0.1, 0.0, 0.1):
        r = R - lateral
        arcs = np.arange(-0.01, (steps - 0.5) * tread * r / R, 0.0005)     # risers 0 .. steps-1
        heights = [_ray_height(m, d, x0 + r * math.sin(a / r), R - r * math.cos(a / r)) for a in arcs]
        jumps = arcs[1:][np.diff(heights) > 0.01]
        assert len(jumps) == steps, (lateral, len(jumps))
        assert np.mean(np.diff(jumps)) == pytest.approx(t.tread_at(lateral), abs=0.001), lateral
    assert t.tread_at(0.1) < t.tread_at(0.0) < t.tread_at(-0.1) and t.tread_at(0.0) == pytest.approx(0.10)
    assert Terrain("stairs:step_height=0.015,tread=0.12").tread_at(0.1) == 0.12
    assert Terrain("ramp:slope_deg=5").tread_at(0.0) is None


@pytest.mark.parametrize("spec", ["spiral:step_height=0.015", "spiral:step_height=0.015,radius=0.72,tread=0.12,steps=12"])
def test_spiral_risers_are_radial_and_the_built_steps_match_height_at(spec):
    # each step is the ring sector between two radial lines: ray casts just before and after every
    # riser, across the whole width, agree with the analytic height_at
    t, m, d = _model(spec)
    x0, R, T, n, W, Lp, H = t._spiral
    dphi = T / R
    for i in range(n + 1):
        for r in np.linspace(R - W / 2 + 0.002, R + W / 2 - 0.002, 7):
            for a in (i * dphi - 0.004 * R / r, i * dphi + 0.004 * R / r, (i + 0.5) * dphi):   # +-4 mm of arc
                if a < 0 or a > n * dphi:
                    continue
                x, y = x0 + r * math.sin(a), R - r * math.cos(a)
                assert _ray_height(m, d, x, y) == pytest.approx(t.height_at(x, y), abs=1e-9), (i, r, a)


def test_flat_progress_and_start_zone():
    t = Terrain("flat")
    assert t.progress((1.2, 0.3)) == pytest.approx(1.2) and t.lateral_offset((1.2, 0.3)) == pytest.approx(0.3)
    rng = np.random.default_rng(0)
    starts = np.array([t.sample_start(rng) for _ in range(500)])
    assert np.all(np.abs(starts[:, 0]) <= 0.25) and np.all(np.abs(starts[:, 1]) <= 0.1)
    assert starts[:, 0].std() > 0.1


@pytest.mark.parametrize("spec, words", [
    ("spiral:steps=60", ["turn through 628 deg", "limit is 305 deg", "at most 26 steps"]),
    ("spiral:radius=0.3", ["turn through 543 deg", "limit is 288 deg", "at most 10 steps"]),
    ("spiral:steps=27", ["turn through 313 deg", "limit is 305 deg"]),
    ("spiral:radius=0.3,width=1.0", ["width=1 is too wide for radius=0.3", "width < 0.58"]),
    ("spiral:radius=0.3,width=0.59,steps=2", ["too wide"]),
    ("spiral:platform_length=2,steps=23", ["top platform (platform_length=2) reaches back into the approach corridor"]),
    ("spiral:platform_length=2,steps=22", ["reaches back into the approach corridor"]),   # behind the start zone
])
def test_spiral_specs_that_overlap_themselves_are_refused_naming_the_limit(spec, words):
    """Each key in range, but together more than one turn (or the platform back over the approach),
    or the inner edge past the helix centre: height_at() would not describe the built boxes."""
    with pytest.raises(TerrainSpecError) as e:
        parse_terrain(spec)
    msg = str(e.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_every_spiral_spec_in_the_repository_still_parses():
    import re
    from pathlib import Path
    root = Path(__file__).resolve().parents[4]
    specs = {"spiral", "spiral:steps=26", "spiral:platform_length=2,steps=21"}   # the limits themselves
    for folder in ("docs", "ros_ws/src", "tools", "tests", "policies", "results"):
        for path in (root / folder).rglob("*"):
            # (this file also holds the refused specs above)
            if path.suffix in (".py", ".md", ".yaml") and path.is_file() and path.name != Path(__file__).name:
                specs |= set(re.findall(r"spiral:[a-z_]+=[0-9.]+(?:,[a-z_]+=[0-9.]+)*", path.read_text(errors="ignore")))
    assert len(specs) > 5
    for spec in sorted(specs):
        t = Terrain(spec)                                       # parses and builds
        assert t._phi_end < 2 * math.pi


def test_an_allowed_spiral_near_the_limit_does_not_overlap_its_approach():
    """At the most steps the limit allows, no step or platform corner lies over the approach corridor."""
    for spec in ("spiral:steps=26", "spiral:platform_length=2,steps=21", "spiral:radius=0.3,width=0.4,steps=4"):
        t = Terrain(spec)
        x0, W = t.feature_x, t.spec["width"]
        for b in t.boxes:
            if b.name.startswith(("spiral_step", "platform")):
                c, s = math.cos(b.yaw), math.sin(b.yaw)
                for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
                    x = b.center[0] + c * sx * b.half[0] - s * sy * b.half[1]
                    y = b.center[1] + s * sx * b.half[0] + c * sy * b.half[1]
                    assert not (x < x0 - 1e-9 and abs(y) < W / 2), (spec, b.name, x, y)


def test_keys_that_count_take_whole_numbers_in_every_family():
    from nermo_sim.terrain import TERRAINS, TerrainSpecError, is_integer_key, parse_terrain
    counted = []
    for family, keys in TERRAINS.items():
        for key, (default, lo, hi, _) in keys.items():
            # bounds of one kind: an int and a float bound would make the key's kind a guess
            assert isinstance(lo, int) == isinstance(hi, int), (family, key)
            if not is_integer_key(family, key):
                continue
            counted.append(f"{family}.{key}")
            required = ",".join(f"{k}={v[2]}" for k, v in keys.items() if v[0] is None and k != key)
            with pytest.raises(TerrainSpecError, match=f"{key}={lo + 0.5} must be an integer"):
                parse_terrain(f"{family}:{key}={lo + 0.5}" + ("," + required if required else ""))
            assert isinstance(parse_terrain(f"{family}:{key}={lo}" + ("," + required if required else "")).params[key], int)
    assert {"stairs.steps", "spiral.steps", "stairs.walls"} <= set(counted)


@pytest.mark.parametrize("spec", ["ramp:slope_deg=10", "stairs:step_height=0.015", "spiral:step_height=0.015"])
def test_the_terrain_is_coloured_as_in_the_paper_and_neighbouring_steps_differ(spec):
    """Paper Fig. 3: purple walls, pink ramps, steps told apart by colour; every terrain box on the
    checker material, so a slope or a riser reads in a rendered frame."""
    from nermo_sim.model import RAMP_RGBA, STEP_RGBAS, WALL_RGBA
    m = mujoco.MjModel.from_xml_string(build_mjcf(spec))
    checker = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_MATERIAL, "terrain_checker")
    boxes = Terrain(spec).boxes
    assert checker >= 0 and boxes
    steps = {}
    for b in boxes:
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, b.name)
        rgba = tuple(np.round(m.geom_rgba[g], 6))
        if b.role == "wall":
            assert rgba == WALL_RGBA and rgba[3] < 0.5, b.name      # see-through: the feet stay visible
            continue
        assert m.geom_matid[g] == checker, b.name
        if b.name.startswith("ramp"):
            assert rgba == RAMP_RGBA, b.name
        elif "step_" in b.name:
            assert rgba in STEP_RGBAS, b.name
            steps[b.name] = rgba
    if "ramp" not in spec:
        names = [b.name for b in boxes if b.name in steps]           # in the order they are climbed
        ups = [n for n in names if "down" not in n]
        assert len(ups) >= 5
        assert all(steps[a] != steps[b] for a, b in zip(ups, ups[1:]))
