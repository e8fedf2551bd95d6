"""Offscreen pictures of the robot on a terrain (MUJOCO_GL=egl or osmesa on headless machines).

    python -m nermo_sim.render docs/images            # one PNG per paper terrain
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

# the spec drawn for each family's image in docs/images (python -m nermo_sim.render docs/images)
FIGURE_SPECS = {"flat": "flat", "ramp": "ramp:slope_deg=10", "stairs": "stairs:step_height=0.015", "spiral": "spiral"}


def render(spec: str, width: int = 960, height: int = 540) -> np.ndarray:
    import mujoco
    from nermo_sim.simulation import Simulation
    sim = Simulation(spec, seed=0)
    for _ in range(20):
        sim.step()
    t = sim.terrain
    cam = mujoco.MjvCamera()
    if t.name == "spiral":
        cam.lookat[:] = (t.feature_x + 0.1, t._spiral[1] * 0.8, 0.12)
        cam.distance, cam.azimuth, cam.elevation = 2.4, -120.0, -40.0
    elif t.name == "flat":
        cam.lookat[:] = (0.0, 0.0, 0.05)
        cam.distance, cam.azimuth, cam.elevation = 0.7, -135.0, -20.0
    else:
        cam.lookat[:] = (t.feature_x * 0.9, 0.0, 0.05)
        cam.distance, cam.azimuth, cam.elevation = 2.0, -115.0, -22.0
    with mujoco.Renderer(sim.model, height, width) as r:
        r.update_scene(sim.data, cam)
        return r.render().copy()


def main(argv=None) -> int:
    import argparse
    p = argparse.ArgumentParser(prog="python -m nermo_sim.render", description=__doc__.split("\n\n")[0])
    p.add_argument("out", nargs="?", default="docs/images", help="folder for terrain_NAME.png (default docs/images)")
    out = Path(p.parse_args(argv).out)
    if out.exists() and not out.is_dir():
        p.error(f"{out} is a file; give a folder")
    out.mkdir(parents=True, exist_ok=True)
    import matplotlib.image
    for name, spec in FIGURE_SPECS.items():
        path = out / f"terrain_{name}.png"
        matplotlib.image.imsave(path, render(spec))
        print(f"{spec:28s} -> {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
