"""MuJoCo digital twin of the NeRmo rat robot: robot model, terrains, GY-521 IMU noise model, the
sim node and the real robot's serial bridge.

    from nermo_sim import Simulation, parse_terrain, TerrainSpecError, ImuConfig

Names are imported lazily so that `nermo_sim.robot` / `nermo_sim.kinematics` stay
importable without MuJoCo.
"""
_EXPORTS = {
    "Simulation": "nermo_sim.simulation",
    "StepResult": "nermo_sim.simulation",
    "CONTROL_DT": "nermo_sim.simulation",
    "PHYSICS_DT": "nermo_sim.model",
    "build_mjcf": "nermo_sim.model",
    "parse_terrain": "nermo_sim.terrain",
    "TerrainSpec": "nermo_sim.terrain",
    "TerrainSpecError": "nermo_sim.terrain",
    "Terrain": "nermo_sim.terrain",
    "ImuConfig": "nermo_sim.imu",
    "ImuSample": "nermo_sim.imu",
    "Gy521": "nermo_sim.imu",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        import importlib
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'nermo_sim' has no attribute {name!r}")
