"""Terrains of the paper (Section V-A), generated from a spec string.

    flat
    ramp:slope_deg=8            flat, up-ramp, plateau, down-ramp, flat
    stairs:step_height=0.01     flat, steps up, landing, steps down, flat
    spiral:step_height=0.015    a helical staircase turning left (radial risers), ending on a platform

Every terrain shares one layout: the robot starts in a 0.5 m (along) x 0.2 m (across)
zone centred on the world origin, facing +x; the feature begins `approach` metres
(default 0.5) ahead of the zone's front edge. The terrain is a list of static boxes
(plus the floor plane) with exact geometry, so step heights and slopes are what the
spec says, and it answers geometric questions analytically (height, progress along
the intended path, lateral offset, goal). numpy only: no MuJoCo, no ROS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


class TerrainSpecError(ValueError):
    """A terrain spec string that names an unknown terrain or key, or a bad value."""


# name -> key -> (default, lower, upper, meaning). None default = required. A key whose bounds
# are written as whole numbers (`(5, 1, 30, ...)`) takes whole numbers only (is_integer_key).
TERRAINS: dict[str, dict[str, tuple]] = {
    "flat": {},
    "ramp": {
        "slope_deg": (None, 5.0, 10.0, "ramp slope [deg]"),
        "ramp_length": (0.8, 0.2, 3.0, "horizontal length of each ramp [m]"),
        "plateau_length": (0.6, 0.2, 3.0, "length of the plateau [m]"),
        "approach": (0.5, 0.1, 3.0, "flat ground between the start zone and the feature [m]"),
        "wall_gap": (0.40, 0.15, 2.0, "clear width between the corridor walls [m]"),
        "walls": (1, 0, 1, "corridor walls on (1) or off (0)"),
    },
    "stairs": {
        "step_height": (None, 0.005, 0.015, "height of each step [m]"),
        "tread": (0.12, 0.05, 0.5, "tread depth [m]"),
        "steps": (5, 1, 30, "number of steps up (and as many down)"),
        "landing_length": (0.6, 0.2, 3.0, "length of the landing [m]"),
        "approach": (0.5, 0.1, 3.0, "flat ground between the start zone and the feature [m]"),
        "wall_gap": (0.40, 0.15, 2.0, "clear width between the corridor walls [m]"),
        "walls": (1, 0, 1, "corridor walls on (1) or off (0)"),
    },
    "spiral": {
        "step_height": (0.015, 0.005, 0.02, "height of each step [m]"),
        "radius": (0.6, 0.3, 3.0, "radius of the helix centre line [m]"),
        "tread": (0.10, 0.05, 0.5, "tread depth along the centre line [m]"),
        "steps": (24, 2, 60, "number of steps before the top platform"),
        "width": (0.30, 0.15, 1.0, "width of the stairs across the centre line [m]"),
        "platform_length": (0.5, 0.2, 2.0, "length of the top platform [m]"),
        "approach": (0.5, 0.1, 3.0, "flat ground between the start zone and the feature [m]"),
        "walls": (1, 0, 1, "side walls on (1) or off (0)"),
    },
}


def is_integer_key(family: str, key: str) -> bool:
    """A key of a family that counts things (steps, walls on/off): its bounds are ints."""
    _, lo, hi, _ = TERRAINS[family][key]
    return isinstance(lo, int) and isinstance(hi, int)


START_ZONE_SIZE = (0.5, 0.2)     # along x, across y [m] (Section V-C)
WALL_THICKNESS = 0.01
WALL_HEIGHT = 0.10               # above the highest point of the track [m]
FLOOR_HALF_WIDTH = 10.0          # the floor plane reaches this far to either side of the track [m]
FAMILIES_WITH_PLATFORM = ("spiral",)   # the courses that end on a top platform (Terrain.on_goal)
PLATFORM_MARGIN = 0.1            # the spiral's top platform is this much wider than the stairs on each side [m]


@dataclass(frozen=True)
class TerrainSpec:
    name: str
    params: dict = field(default_factory=dict)

    def __str__(self) -> str:
        keys = ",".join(f"{k}={self.params[k]:g}" for k in sorted(self.params)
                        if self.params[k] != TERRAINS[self.name][k][0])
        return self.name + (":" + keys if keys else "")

    def __getitem__(self, key):
        return self.params[key]


def _choices() -> str:
    parts = []
    for name, keys in TERRAINS.items():
        if not keys:
            parts.append(name)
            continue
        ks = ", ".join(f"{k} in [{lo:g}, {hi:g}]" + ("" if d is None else f" (default {d:g})")
                       for k, (d, lo, hi, _) in keys.items())
        parts.append(f"{name}:{ks}")
    return "; ".join(parts)


def parse_terrain(spec: "str | TerrainSpec") -> TerrainSpec:
    """Parse 'name[:key=value,...]' into a TerrainSpec, or raise TerrainSpecError naming the choices."""
    if isinstance(spec, TerrainSpec):
        return spec
    if not isinstance(spec, str) or not spec.strip():
        raise TerrainSpecError(f"empty terrain spec; valid terrains: {_choices()}")
    text = spec.strip()
    name, _, rest = text.partition(":")
    name = name.strip()
    if name not in TERRAINS:
        raise TerrainSpecError(f"unknown terrain {name!r} in {text!r}; valid terrains: {_choices()}")
    keys = TERRAINS[name]
    values = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq:
            raise TerrainSpecError(f"terrain {name!r}: expected key=value, got {item!r}; keys: "
                                   + (", ".join(keys) or "none"))
        if key not in keys:
            raise TerrainSpecError(f"terrain {name!r} has no key {key!r}; its keys: "
                                   + (", ".join(f"{k} ({m})" for k, (_, _, _, m) in keys.items()) or "none"))
        if key in values:
            raise TerrainSpecError(f"terrain {name!r}: {key} is given twice in {text!r}")
        try:
            v = float(value)
        except ValueError:
            raise TerrainSpecError(f"terrain {name!r}: {key}={value.strip()!r} is not a number") from None
        _, lo, hi, meaning = keys[key]
        if not (math.isfinite(v) and lo <= v <= hi):
            raise TerrainSpecError(f"terrain {name!r}: {key}={value.strip()} is out of range [{lo:g}, {hi:g}] ({meaning})")
        if is_integer_key(name, key):
            if v != int(v):
                raise TerrainSpecError(f"terrain {name!r}: {key}={value.strip()} must be an integer")
            v = int(v)
        values[key] = v
    for key, (default, lo, hi, meaning) in keys.items():
        if key not in values:
            if default is None:
                raise TerrainSpecError(f"terrain {name!r} needs {key} in [{lo:g}, {hi:g}] ({meaning}), "
                                       f"e.g. '{name}:{key}={(lo + hi) / 2:g}'")
            values[key] = default
    check = FAMILY_CHECKS.get(name)
    if check is not None:       # what no single key's range can say (TerrainSpecError naming the limit)
        check(values)
    return TerrainSpec(name, values)


def _check_spiral(p: dict) -> None:
    """Keys that are each in range can still make a spiral that overlaps itself, and then
    height_at() and progress() no longer describe the built boxes: refuse those, naming the limit.

    Seen from the helix centre the steps turn through steps * tread / radius and the top
    platform (a straight box along the last tangent) on to the angle of its far inner corner;
    all of it must end before the angle at which the outer edge of the stairs (with its wall)
    would come back into the approach corridor: less than one turn. The top platform must not
    reach into the corridor either, nor across its line behind the start zone.
    """
    R, T, n, W, Lp = p["radius"], p["tread"], p["steps"], p["width"], p["platform_length"]
    if not W / 2 + WALL_THICKNESS < R:
        raise TerrainSpecError(f"terrain 'spiral': width={W:g} is too wide for radius={R:g}: the inner edge of the "
                               f"stairs and its wall must stay outside the helix centre (width < "
                               f"{2 * (R - WALL_THICKNESS):g} for this radius)")
    c = W / 2 + WALL_THICKNESS                      # half-width of the approach corridor, walls included
    limit = 2 * math.pi - math.acos((R - c) / (R + c))
    inner = R - W / 2 - PLATFORM_MARGIN             # the platform's inner edge, from the helix centre
    helix = n * T / R
    platform_turn = math.atan2(Lp, inner) if inner > 0 else math.pi
    if not helix + platform_turn < limit:
        most = math.ceil((limit - platform_turn) / (T / R)) - 1          # the most steps that fit
        raise TerrainSpecError(f"terrain 'spiral': steps={n}, tread={T:g}, radius={R:g} and platform_length={Lp:g} "
                               f"turn through {math.degrees(helix + platform_turn):.0f} deg (steps "
                               f"{math.degrees(helix):.0f} deg, then the top platform) around the helix centre; with "
                               f"width={W:g} the limit is {math.degrees(limit):.0f} deg, where the spiral would come back "
                               f"over its own approach "
                               f"({f'at most {most} steps' if most >= 2 else 'not even 2 steps fit'} with "
                               "this tread and platform): fewer steps, a shorter tread or platform, or a larger radius")
    x0 = START_ZONE_SIZE[0] / 2 + p["approach"]     # the first riser; the helix centre is (x0, R)
    tx, ty = math.cos(helix), math.sin(helix)
    ex, ey = x0 + R * ty, R - R * tx
    hw = W / 2 + PLATFORM_MARGIN
    platform = [(ex + tx * a - ty * b, ey + ty * a + tx * b) for a, b in ((0, -hw), (Lp, -hw), (Lp, hw), (0, hw))]
    corridor = [(-1e6, -c), (x0, -c), (x0, c), (-1e6, c)]          # the approach line, all the way back
    if _rectangles_overlap(platform, corridor):
        raise TerrainSpecError(f"terrain 'spiral': the top platform (platform_length={Lp:g}) reaches back into the "
                               f"approach corridor (x < {x0:g}, |y| < {c:g}); use a shorter platform, fewer steps or "
                               "a shorter tread")


# family -> a check of its keys together (after each key's own range): a new family's geometric
# limits go here, so a spec that cannot be built is one error line, not a failure in its builder
FAMILY_CHECKS = {"spiral": _check_spiral}


def _rectangles_overlap(a, b) -> bool:
    """Two rectangles given by their corners in order overlap (separating axis test)."""
    for poly in (a, b):
        for (x1, y1), (x2, y2) in zip(poly[:2], poly[1:3]):
            nx, ny = y1 - y2, x2 - x1                     # normal of an edge (two edges suffice per rectangle)
            pa = [x * nx + y * ny for x, y in a]
            pb = [x * nx + y * ny for x, y in b]
            if max(pa) <= min(pb) or max(pb) <= min(pa):
                return False
    return True


@dataclass(frozen=True)
class Box:
    """A static box: centre (3,), half sizes (3,), yaw about z and pitch about y [rad], and a role."""
    name: str
    center: tuple
    half: tuple
    yaw: float = 0.0
    pitch: float = 0.0
    role: str = "ground"          # ground | wall

    def quat(self) -> tuple:
        """wxyz of R = Rz(yaw) Ry(pitch)."""
        cy, sy = math.cos(self.yaw / 2), math.sin(self.yaw / 2)
        cp, sp = math.cos(self.pitch / 2), math.sin(self.pitch / 2)
        return (cy * cp, -sy * sp, cy * sp, sy * cp)


class Terrain:
    """Geometry and geometric queries of one terrain. Track along +x from the start zone."""

    def __init__(self, spec: "str | TerrainSpec"):
        self.spec = parse_terrain(spec)
        p = self.spec.params
        self.name = self.spec.name
        self.track_heading = 0.0
        self.start_zone = {"center": (0.0, 0.0), "size": START_ZONE_SIZE}
        self.start_x = 0.0
        self.feature_x = START_ZONE_SIZE[0] / 2 + p.get("approach", 0.5)
        self.boxes: list[Box] = []
        self.max_height = 0.0
        getattr(self, f"_build_{self.name}")(p)

    # ------------------------------------------------------------------ builders
    def _build_flat(self, p):
        self.length = 8.0

    def _walls(self, x0, x1, gap, top):
        c = (0.5 * (x0 + x1), 0.0, 0.5 * top)
        for side, sgn in (("left", 1), ("right", -1)):
            self.boxes.append(Box(f"wall_{side}", (c[0], sgn * (gap / 2 + WALL_THICKNESS / 2), c[2]),
                                  (0.5 * (x1 - x0), WALL_THICKNESS / 2, 0.5 * top), role="wall"))

    def _build_ramp(self, p):
        th = math.radians(p["slope_deg"])
        L, P = p["ramp_length"], p["plateau_length"]
        h = L * math.tan(th)
        x0 = self.feature_x
        self._ramp = (x0, x0 + L, x0 + L + P, x0 + 2 * L + P, h, th)
        t = 0.02  # slab thickness below the ramp surface
        hyp = L / math.cos(th)
        for name, xa, za, sgn in (("ramp_up", x0, 0.0, 1), ("ramp_down", x0 + L + P, h, -1)):
            # surface from (xa, za) to (xa + L, za + sgn*h); slab centre half a thickness below it
            mx, mz = xa + L / 2, za + sgn * h / 2
            nx, nz = -sgn * math.sin(th), math.cos(th)           # surface normal
            self.boxes.append(Box(name, (mx - nx * t / 2, 0.0, mz - nz * t / 2),
                                  (hyp / 2, 0.5, t / 2), pitch=-sgn * th))
        self.boxes.append(Box("plateau", (x0 + L + P / 2, 0.0, h / 2), (P / 2, 0.5, h / 2)))
        self.max_height = h
        self.length = x0 + 2 * L + P + 3.0
        if p["walls"]:
            self._walls(-0.6, self.length, p["wall_gap"], h + WALL_HEIGHT)

    def _build_stairs(self, p):
        H, T, n, Lz = p["step_height"], p["tread"], p["steps"], p["landing_length"]
        x0 = self.feature_x
        self._stairs = (x0, H, T, n, Lz)
        for i in range(n):
            top = (i + 1) * H
            self.boxes.append(Box(f"step_up_{i}", (x0 + (i + 0.5) * T, 0.0, top / 2), (T / 2, 0.5, top / 2)))
        xl = x0 + n * T
        top = (n + 1) * H
        self.boxes.append(Box("landing", (xl + Lz / 2, 0.0, top / 2), (Lz / 2, 0.5, top / 2)))
        xd = xl + Lz
        for i in range(n):
            top = (n - i) * H
            self.boxes.append(Box(f"step_down_{i}", (xd + (i + 0.5) * T, 0.0, top / 2), (T / 2, 0.5, top / 2)))
        self.max_height = (n + 1) * H
        self.length = xd + n * T + 3.0
        if p["walls"]:
            self._walls(-0.6, self.length, p["wall_gap"], self.max_height + WALL_HEIGHT)

    def _build_spiral(self, p):
        H, R, T, n, W, Lp = p["step_height"], p["radius"], p["tread"], p["steps"], p["width"], p["platform_length"]
        x0 = self.feature_x
        self._spiral = (x0, R, T, n, W, Lp, H)
        self.center = (x0, R)
        dphi = T / R
        # Step i is the ring sector from angle i*dphi to (i+1)*dphi, built as one box whose back face
        # lies on the radial line at i*dphi: the risers are radial, as on a real spiral staircase and
        # as height_at() answers. In the box frame (x along the tangent at i*dphi, y towards the
        # helix centre, origin on the centre line) the sector spans x in [0, (R + W/2) sin dphi] and
        # y in [-W/2, W/2 + (R - W/2)(1 - cos dphi)]; what the box covers beyond the next radial line
        # lies under the next, higher step (or the platform).
        length = (R + W / 2) * math.sin(dphi) + 1e-3
        y_lo, y_hi = -W / 2, W / 2 + (R - W / 2) * (1.0 - math.cos(dphi))
        off_x, off_y = length / 2, (y_lo + y_hi) / 2                      # box centre in the box frame
        for i in range(n):
            a = i * dphi
            top = (i + 1) * H
            tx, ty = math.cos(a), math.sin(a)                                 # tangent; inward normal (-ty, tx)
            bx, by = x0 + R * ty, R - R * tx                                  # back face on the centre line
            cx, cy = bx + tx * off_x - ty * off_y, by + ty * off_x + tx * off_y
            self.boxes.append(Box(f"spiral_step_{i}", (cx, cy, top / 2), (length / 2, (y_hi - y_lo) / 2, top / 2),
                                  yaw=a))
            if p["walls"]:
                phi = (i + 0.5) * dphi
                wtop = top + WALL_HEIGHT
                for side, off in (("in", -(W / 2 + WALL_THICKNESS / 2)), ("out", W / 2 + WALL_THICKNESS / 2)):
                    r = R + off
                    hl = 0.5 * T * r / R + 1e-3
                    self.boxes.append(Box(f"spiral_wall_{side}_{i}", (x0 + r * math.sin(phi), R - r * math.cos(phi), wtop / 2),
                                          (hl, WALL_THICKNESS / 2, wtop / 2), yaw=phi, role="wall"))
        phi_end = n * dphi
        self._phi_end = phi_end
        top = (n + 1) * H
        tx, ty = math.cos(phi_end), math.sin(phi_end)          # tangent at the end of the helix
        ex, ey = x0 + R * math.sin(phi_end), R - R * math.cos(phi_end)
        self._platform = (ex, ey, tx, ty)
        self.boxes.append(Box("platform", (ex + tx * Lp / 2, ey + ty * Lp / 2, top / 2),
                              (Lp / 2, W / 2 + PLATFORM_MARGIN, top / 2), yaw=phi_end))
        self.max_height = top
        self.length = x0 + R * phi_end + Lp
        if p["walls"]:
            # approach corridor walls up to the first step
            self._walls(-0.6, x0, W, WALL_HEIGHT)

    # ------------------------------------------------------------------ queries
    @property
    def floor_half_size(self) -> tuple[float, float]:
        """Half-extents (x, y) of the drawn floor around the origin [m] (MuJoCo's plane collides
        everywhere; its size is what the viewer draws): the world of the terrain, where a start pose may lie."""
        return (max(10.0, self.length + 2), FLOOR_HALF_WIDTH)

    def check_start(self, x: float, y: float, yaw: float) -> None:
        """ValueError unless (x [m], y [m], yaw [rad]) are finite and (x, y) lies within the floor."""
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw)):
            raise ValueError(f"start pose must be finite numbers (x [m], y [m], yaw [rad]), got ({x}, {y}, {yaw})")
        hx, hy = self.floor_half_size
        if abs(x) > hx or abs(y) > hy:
            raise ValueError(f"start ({x:g}, {y:g}) lies outside the world of terrain {self.spec}: "
                             f"|x| <= {hx:g} m and |y| <= {hy:g} m (its floor)")

    def height_at(self, x: float, y: float) -> float:
        """Height of the walking surface at (x, y) [m] (ignores walls)."""
        if self.name == "ramp":
            x0, x1, x2, x3, h, th = self._ramp
            if abs(y) > 0.5 or x <= x0 or x >= x3:
                return 0.0
            if x < x1:
                return (x - x0) * math.tan(th)
            if x <= x2:
                return h
            return h - (x - x2) * math.tan(th)
        if self.name == "stairs":
            x0, H, T, n, Lz = self._stairs
            if abs(y) > 0.5 or x < x0:
                return 0.0
            i = int((x - x0) // T)
            if i < n:
                return (i + 1) * H
            xd = x0 + n * T + Lz
            if x < xd:
                return (n + 1) * H
            j = int((x - xd) // T)
            return (n - j) * H if j < n else 0.0
        if self.name == "spiral":
            x0, R, T, n, W, Lp, H = self._spiral
            s, lat = self._spiral_path(x, y)
            s_feat = s - (x0 - self.start_x)
            if s_feat < 0 or abs(lat) > W / 2:
                return 0.0
            i = int(s_feat // T)
            if i < n:
                return (i + 1) * H
            if s_feat <= n * T + Lp and abs(lat) <= W / 2 + PLATFORM_MARGIN:
                return (n + 1) * H
            return 0.0
        return 0.0

    def _spiral_path(self, x, y):
        """(arc length from the start zone centre along the centre line, lateral offset, + = left)."""
        x0, R, T, n, W, Lp, H = self._spiral
        dx, dy = x - x0, y - R
        phi = math.atan2(dx, -dy) % (2 * math.pi)
        ex, ey, tx, ty = self._platform
        along = (x - ex) * tx + (y - ey) * ty
        candidates = []
        if x <= x0:
            candidates.append((x - self.start_x, y))
        if phi <= self._phi_end:
            candidates.append(((x0 - self.start_x) + R * phi, R - math.hypot(dx, dy)))
        if along >= 0:
            candidates.append(((x0 - self.start_x) + R * self._phi_end + along, -(x - ex) * ty + (y - ey) * tx))
        if not candidates:
            candidates.append(((x0 - self.start_x) + R * min(phi, self._phi_end), R - math.hypot(dx, dy)))
        return min(candidates, key=lambda c: abs(c[1]))

    def flight_up(self) -> tuple[float, float, int] | None:
        """The steps up of stairs and the spiral: (progress of the first riser [m], tread along the
        path [m], steps; the landing or platform is one riser more). None for other terrains."""
        if self.name == "stairs":
            x0, _, tread, n, _ = self._stairs
        elif self.name == "spiral":
            x0, _, tread, n, *_ = self._spiral
        else:
            return None
        return x0 - self.start_x, tread, n

    def tread_at(self, lateral: float) -> float | None:
        """The tread [m] under a line `lateral` metres left of the centre line (+ = left, as
        lateral_offset): the stairs' tread everywhere; on the left-turning spiral the tread
        scales with the radius, tread * (R - lateral) / R. None for terrains without steps up."""
        if self.name == "stairs":
            return self._stairs[2]
        if self.name == "spiral":
            _, R, T, *_ = self._spiral
            return T * (R - float(lateral)) / R
        return None

    def progress(self, position) -> float:
        """Metres advanced along the intended path from the start zone centre."""
        x, y = float(position[0]), float(position[1])
        if self.name == "spiral":
            return self._spiral_path(x, y)[0]
        return x - self.start_x

    def lateral_offset(self, position) -> float:
        """Metres off the intended line (+ = left of the direction of travel)."""
        x, y = float(position[0]), float(position[1])
        if self.name == "spiral":
            return self._spiral_path(x, y)[1]
        return y

    def heading_at(self, position) -> float:
        """Intended direction of travel at a position [rad]."""
        if self.name != "spiral":
            return self.track_heading
        x0, R = self._spiral[0], self._spiral[1]
        s = self._spiral_path(float(position[0]), float(position[1]))[0] - (x0 - self.start_x)
        return float(np.clip(s / R, 0.0, self._phi_end))

    def on_goal(self, position) -> bool:
        """On the top platform (a task with `goal: platform`); the other families have none, and
        their tasks count progress (`goal: progress`, `success_progress`)."""
        if self.name not in FAMILIES_WITH_PLATFORM:
            raise ValueError(f"terrain {self.spec!r} has no top platform; only {', '.join(FAMILIES_WITH_PLATFORM)} "
                             "courses end on one")
        x0, R, T, n, W, Lp, H = self._spiral
        s, lat = self._spiral_path(float(position[0]), float(position[1]))
        s0 = (x0 - self.start_x) + n * T
        return s0 <= s <= s0 + Lp and abs(lat) <= W / 2 + PLATFORM_MARGIN

    def sample_start(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """A start pose (x, y, yaw) drawn uniformly in the start zone, facing the track."""
        (cx, cy), (sx, sy) = self.start_zone["center"], self.start_zone["size"]
        return (cx + rng.uniform(-sx / 2, sx / 2), cy + rng.uniform(-sy / 2, sy / 2), self.track_heading)
