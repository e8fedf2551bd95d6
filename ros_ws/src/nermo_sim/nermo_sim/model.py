"""MJCF generator: robot description (robot.yaml) + terrain -> one MuJoCo model (XML string).

Our own model from primitive geoms: a two-segment trunk (front 'base_link' with the
free joint and the IMU; rear segment on the spine joints), head, tail, and four
planar two-link legs ending in sphere feet. Every number comes from robot.yaml;
nothing here restates a dimension. Terrain boxes come from nermo_sim.terrain.
"""
from __future__ import annotations

import re
from xml.sax.saxutils import quoteattr

from nermo_sim.robot import LEG_ORDER, RobotDescription, load_description
from nermo_sim.terrain import Terrain

PHYSICS_DT = 0.002
OFFSCREEN_SIZE = (1280, 720)              # [px] the offscreen buffer (visual/global): the largest rendered frame
FOOT_FRICTION = (1.0, 0.005, 0.0001)   # sliding, torsional, rolling (rubber-tipped feet on wood/PLA)

# The terrain's colours, after the paper's Fig. 3 (purple walls, pink ramps, steps told apart by
# colour), on a 5 cm checker so that a slope or a riser reads in a rendered frame. Visual only:
# no physics field depends on them.
WALL_RGBA = (0.55, 0.35, 0.75, 0.15)
RAMP_RGBA = (0.95, 0.6, 0.72, 1.0)
LEVEL_RGBA = (0.85, 0.85, 0.88, 1.0)      # plateau, landing, platform
STEP_RGBAS = ((0.95, 0.75, 0.35, 1.0), (0.55, 0.8, 0.55, 1.0), (0.5, 0.7, 0.95, 1.0))
CHECKER_PER_M = 10                        # texture repeats per metre (two squares each: 5 cm)


def _v(*xs) -> str:
    return " ".join(f"{float(x):.10g}" for x in xs)


def robot_body_xml(d: RobotDescription) -> str:
    r = d.raw
    tr = r["trunk"]
    hx, hy, hz = tr["half_size"]
    half_mass = tr["mass"] / 2
    leg = r["leg"]
    l1, l2 = leg["thigh_length"], leg["shank_length"]
    axis_pitch = "0 -1 0"       # hip and knee hinges about body -y (see robot.yaml sign conventions)
    rng = {j.name: (j.lower, j.upper) for j in d.joints}

    def leg_xml(name: str, origin_x: float = 0.0) -> str:
        hip, knee = d.leg_joints(name)
        px, py, pz = r["legs"][name]["hip"]
        px -= origin_x
        n = name.lower()
        return f"""
      <body name="{n}_thigh" pos="{_v(px, py, pz)}">
        <joint name="{hip}" class="servo" axis="{axis_pitch}" range="{_v(*rng[hip])}"/>
        <geom name="{n}_thigh" type="capsule" fromto="0 0 0 0 0 {-l1:.6g}" size="{leg['thigh_radius']}" mass="{leg['thigh_mass']}" rgba="0.85 0.55 0.2 1"/>
        <body name="{n}_shank" pos="0 0 {-l1:.6g}">
          <joint name="{knee}" class="servo" axis="{axis_pitch}" range="{_v(*rng[knee])}"/>
          <geom name="{n}_shank" type="capsule" fromto="0 0 0 0 0 {-l2:.6g}" size="{leg['shank_radius']}" mass="{leg['shank_mass']}" rgba="0.9 0.9 0.9 1"/>
          <geom name="{n}_foot" class="foot" pos="0 0 {-l2:.6g}" size="{leg['foot_radius']}"/>
          <site name="{n}_foot" pos="0 0 {-l2:.6g}" size="0.002"/>
        </body>
      </body>"""

    head, tail, imu = r["head"], r["tail"], r["imu"]
    front_legs = "".join(leg_xml(n) for n in LEG_ORDER if r["legs"][n]["hip"][0] > 0)
    rear_legs = "".join(leg_xml(n, r["spine"]["joint_x"]) for n in LEG_ORDER if r["legs"][n]["hip"][0] <= 0)
    sx = r["spine"]["joint_x"]
    return f"""
    <body name="base_link" pos="0 0 0.2">
      <freejoint name="root"/>
      <geom name="trunk_front" type="box" pos="{_v((hx + sx) / 2, 0, 0)}" size="{_v((hx - sx) / 2, hy, hz)}" mass="{half_mass}" rgba="0.25 0.3 0.4 1"/>
      <site name="{imu['site']}" pos="{_v(*imu['position'])}" size="0.004" rgba="1 0 0 1"/>
      <body name="head" pos="{_v(*head['offset'])}">
        <joint name="head_yaw" class="servo" axis="0 0 1" range="{_v(*rng['head_yaw'])}"/>
        <joint name="head_pitch" class="servo" axis="0 -1 0" range="{_v(*rng['head_pitch'])}"/>
        <geom name="head" type="capsule" fromto="0 0 0 {head['length']} 0 0" size="{head['radius']}" mass="{head['mass']}" rgba="0.6 0.6 0.65 1"/>
      </body>{front_legs}
      <body name="rear" pos="{_v(sx, 0, 0)}">
        <joint name="spine_flex" class="servo" axis="0 0 1" range="{_v(*rng['spine_flex'])}"/>
        <joint name="spine_tilt" class="servo" axis="0 1 0" range="{_v(*rng['spine_tilt'])}"/>
        <geom name="trunk_rear" type="box" pos="{_v((-hx - sx) / 2, 0, 0)}" size="{_v((hx + sx) / 2, hy, hz)}" mass="{half_mass}" rgba="0.25 0.3 0.4 1"/>
        <body name="tail" pos="{_v(tail['offset'][0] - sx, *tail['offset'][1:])}">
          <joint name="tail_yaw" class="servo" axis="0 0 1" range="{_v(*rng['tail_yaw'])}"/>
          <geom name="tail" type="capsule" fromto="0 0 0 {-tail['length']} 0 0" size="{tail['radius']}" mass="{tail['mass']}" rgba="0.9 0.7 0.7 1"/>
        </body>{rear_legs.replace(chr(10) + '      ', chr(10) + '        ')}
      </body>
    </body>"""


def terrain_rgba(box) -> tuple:
    """The colour of a terrain box, by its role and name (steps cycle through STEP_RGBAS by index)."""
    if box.role == "wall":
        return WALL_RGBA
    if box.name.startswith("ramp"):
        return RAMP_RGBA
    step = re.fullmatch(r"(?:\w+_)?step_(?:up_|down_)?(\d+)", box.name)
    if step:
        return STEP_RGBAS[int(step.group(1)) % len(STEP_RGBAS)]
    return LEVEL_RGBA


def terrain_xml(t: Terrain) -> str:
    out = []
    for b in t.boxes:
        cls = "wall" if b.role == "wall" else "terrain"
        out.append(f'    <geom name={quoteattr(b.name)} class="{cls}" type="box" pos="{_v(*b.center)}" '
                   f'size="{_v(*b.half)}" quat="{_v(*b.quat())}" rgba="{_v(*terrain_rgba(b))}"/>')
    return "\n".join(out)


def build_mjcf(terrain: "Terrain | str" = "flat", description: RobotDescription | None = None) -> str:
    """The complete MJCF of NeRmo on a terrain."""
    d = description or load_description()
    t = terrain if isinstance(terrain, Terrain) else Terrain(terrain)
    s = d.raw["servo"]
    actuators = "\n".join(
        f'    <position name="{j.name}" joint="{j.name}" class="servo" ctrlrange="{_v(j.lower, j.upper)}"/>'
        for j in d.joints)
    imu_site = d.raw["imu"]["site"]
    return f"""<mujoco model="{d.raw['name']}">
  <!-- generated by nermo_sim.model from robot.yaml and terrain '{t.spec}'; do not edit -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{PHYSICS_DT}" integrator="implicitfast" gravity="0 0 -9.81">
    <!-- one kinematic tree is one constraint island: finding islands each step only costs time
         (~3 us of ~45); with it off every state is the same bit for bit (test_step_block.py) -->
    <flag island="disable"/>
  </option>
  <size memory="8M"/>
  <visual>
    <global offwidth="{OFFSCREEN_SIZE[0]}" offheight="{OFFSCREEN_SIZE[1]}"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.6 0.6 0.6"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512" rgb1="0.55 0.6 0.65" rgb2="0.45 0.5 0.55"/>
    <material name="grid" texture="grid" texrepeat="20 20" reflectance="0.05"/>
    <texture name="terrain_checker" type="2d" builtin="checker" width="64" height="64" rgb1="1 1 1" rgb2="0.9 0.9 0.9"/>
    <material name="terrain_checker" texture="terrain_checker" texrepeat="{CHECKER_PER_M} {CHECKER_PER_M}" texuniform="true"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.8 0.85 0.9" rgb2="0.3 0.35 0.45" width="256" height="256"/>
  </asset>
  <default>
    <geom contype="1" conaffinity="0" condim="3" friction="{_v(*FOOT_FRICTION)}"/>
    <default class="servo">
      <!-- DC-motor servo: clipped P drive plus back-EMF damping stall/no-load speed -->
      <joint armature="{s['armature']}" damping="{s['torque_limit'] / s['speed_limit']:.6g}" frictionloss="{s.get('friction', 0.0)}"/>
      <position kp="{s['kp']}" forcerange="{_v(-s['torque_limit'], s['torque_limit'])}"/>
    </default>
    <default class="foot">
      <geom type="sphere" condim="3" rgba="0.15 0.15 0.15 1"/>
    </default>
    <default class="terrain">
      <geom contype="0" conaffinity="1" material="terrain_checker" solref="0.01 1"/>
    </default>
    <default class="wall">
      <geom contype="0" conaffinity="1" solref="0.01 1"/>
    </default>
  </default>
  <worldbody>
    <light name="sun" pos="1 -1 3" dir="-0.3 0.3 -1" directional="true"/>
    <geom name="floor" class="terrain" type="plane" size="{t.floor_half_size[0]:.6g} {t.floor_half_size[1]:.6g} 0.1" material="grid" rgba="1 1 1 1"/>
{terrain_xml(t)}
{robot_body_xml(d)}
  </worldbody>
  <actuator>
{actuators}
  </actuator>
  <sensor>
    <gyro name="imu_gyro" site="{imu_site}"/>
    <accelerometer name="imu_accel" site="{imu_site}"/>
  </sensor>
</mujoco>
"""


def main(argv=None) -> int:
    """`python -m nermo_sim.model [--terrain SPEC] [--out FILE]`: write the generated scene MJCF,
    e.g. to open it in MuJoCo's viewer (`python -m mujoco.viewer --mjcf FILE`)."""
    import argparse
    import sys

    from nermo_sim.terrain import TerrainSpecError
    p = argparse.ArgumentParser(prog="python -m nermo_sim.model", description=main.__doc__)
    p.add_argument("--terrain", default="flat", help="terrain spec (default flat)")
    p.add_argument("--out", default="-", help="output file ('-' = stdout)")
    args = p.parse_args(argv)
    try:
        xml = build_mjcf(args.terrain)
    except TerrainSpecError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.out == "-":
        sys.stdout.write(xml)
    else:
        with open(args.out, "w") as f:
            f.write(xml)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
