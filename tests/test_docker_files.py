"""docker/: no Docker engine here, so check what can be checked without one: every service
runs an executable that exists, every file it names is in the image, and the build context
leaves out the host's venv and colcon outputs."""
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
IMAGE_ROOT = "/opt/nermo/"          # WORKDIR and COPY target of docker/Dockerfile
COMPOSE = yaml.safe_load((ROOT / "docker" / "compose.yaml").read_text())


def test_dockerfile_copies_the_repo_where_compose_expects_it():
    text = (ROOT / "docker" / "Dockerfile").read_text()
    assert f"COPY . {IMAGE_ROOT.rstrip('/')}" in text and f"WORKDIR {IMAGE_ROOT.rstrip('/')}" in text


@pytest.mark.parametrize("service", sorted(COMPOSE["services"]))
def test_service_runs_an_installed_executable_with_files_that_exist(service):
    cmd = [str(c) for c in COMPOSE["services"][service]["command"]]
    assert cmd[0] == "run", cmd
    package, executable = cmd[1], cmd[2]
    assert (ROOT / "ros_ws" / "install" / package / "lib" / package / executable).is_file(), cmd
    for arg in cmd[3:]:
        value = arg.split(":=", 1)[-1]
        if value.startswith(IMAGE_ROOT):
            assert (ROOT / value[len(IMAGE_ROOT):]).exists(), f"{service}: {value} is not in the repo"


def test_build_context_leaves_out_host_builds():
    ignored = {line.strip() for line in (ROOT / ".dockerignore").read_text().splitlines()
               if line.strip() and not line.startswith("#")}
    assert {".venv", "ros_ws/build", "ros_ws/install", "runs"} <= ignored


def test_rosdep_reads_every_package_xml_before_the_sources_are_copied():
    """The image's rosdep step sees each package's package.xml (one COPY per package), and comes
    before `COPY . /opt/nermo`, so a code edit does not re-run apt and the torch download."""
    text = (ROOT / "docker" / "Dockerfile").read_text()
    packages = sorted(p.parent.name for p in (ROOT / "ros_ws" / "src").glob("*/package.xml"))
    assert packages
    for name in packages:
        assert f"COPY ros_ws/src/{name}/package.xml /tmp/nermo_src/{name}/package.xml" in text, name
    assert text.index("rosdep install --from-paths /tmp/nermo_src") < text.index(f"COPY . {IMAGE_ROOT.rstrip('/')}")
    assert text.index("torch==") < text.index(f"COPY . {IMAGE_ROOT.rstrip('/')}")
