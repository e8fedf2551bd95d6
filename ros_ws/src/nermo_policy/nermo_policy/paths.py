"""Where nermo_policy's data files (config/*.yaml) live.

The YAML files sit in the package's source tree (ros_ws/src/nermo_policy/config) and are
installed to share/nermo_policy/config by setup.py. With colcon --symlink-install the
Python package is imported from the source tree, so the source copy is found first;
an ordinary install falls back to the ament share directory.
"""
from __future__ import annotations

from pathlib import Path


def config_dir() -> Path:
    source = Path(__file__).resolve().parent.parent / "config"
    if (source / "tasks").is_dir():     # the source tree (a plain install puts site-packages/ here)
        return source
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory("nermo_policy")) / "config"
    except Exception as exc:  # pragma: no cover - only without a source tree and an install
        raise FileNotFoundError(f"cannot find nermo_policy's config directory (looked in {source}): {exc}") from exc


def tasks_dir() -> Path:
    return config_dir() / "tasks"
