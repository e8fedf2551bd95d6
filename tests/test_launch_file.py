"""The ROS 2 launch file for real installs (ros_ws/src/nermo_policy/launch/nermo_stack.launch.py).

`launch` is not installed on the development machines, so the file cannot be run here: it is
parsed (ast) and every Node(package=..., executable=...) it names must exist as an
executable in the built workspace (ros_ws/install/<pkg>/lib/<pkg>/<exe>); its parameters must
be ones the nodes declare, and it must be installed by nermo_policy's setup.py."""
import ast
import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / "ros_ws" / "src" / "nermo_policy" / "launch" / "nermo_stack.launch.py"
INSTALL = ROOT / "ros_ws" / "install"


def _nodes(tree):
    out = []
    for call in ast.walk(tree):
        if isinstance(call, ast.Call) and getattr(call.func, "id", None) == "Node":
            kw = {k.arg: k.value for k in call.keywords}
            pkg, exe = kw.get("package"), kw.get("executable")
            assert isinstance(pkg, ast.Constant) and isinstance(exe, ast.Constant), ast.dump(call)[:200]
            params = set()
            if "parameters" in kw:
                for d in ast.walk(kw["parameters"]):
                    if isinstance(d, ast.Dict):
                        params |= {k.value for k in d.keys if isinstance(k, ast.Constant)}
            out.append((pkg.value, exe.value, params))
    return out


def test_launch_file_names_installed_executables():
    tree = ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))
    nodes = _nodes(tree)
    assert {e for _, e, _ in nodes} >= {"sim_node", "perception_node", "policy_node", "decoder_node", "serial_bridge"}
    for pkg, exe, _ in nodes:
        path = INSTALL / pkg / "lib" / pkg / exe
        assert path.is_file() and os.access(path, os.X_OK), f"{pkg}/{exe} named in the launch file is not installed at {path}"
    assert any(isinstance(f, ast.FunctionDef) and f.name == "generate_launch_description" for f in tree.body)


def test_launch_parameters_are_declared_by_the_nodes():
    src = ROOT / "ros_ws" / "src"
    sources = {"sim_node": src / "nermo_sim/nermo_sim/sim_node.py",
               "serial_bridge": src / "nermo_sim/nermo_sim/serial/bridge_node.py",
               "decoder_node": src / "nermo_policy/nermo_policy/decoder_node.py",
               "policy_node": src / "nermo_policy/nermo_policy/policy_node.py",
               "perception_node": src / "nermo_perception/nermo_perception/perception_node.py"}
    for _, exe, params in _nodes(ast.parse(LAUNCH.read_text())):
        text = sources[exe].read_text()
        # declare_parameter("name", ...), nermo_topics.params.param(self, "name", ...) or the
        # bridge's self._positive("name", ...)
        declared = set(re.findall(r'(?:declare_parameter\(|param\(self,|_positive\()\s*"([a-z_]+)"', text)) | {"use_sim_time"}
        if exe == "perception_node":
            declared |= set(re.findall(r'^\s+"([a-z_]+)":', text, re.M))      # its PARAMETERS table
        unknown = params - declared
        assert not unknown, f"launch file sets {sorted(unknown)} on {exe}, which declares {sorted(declared)}"


def test_the_decoder_gets_the_policy_so_it_runs_the_policys_gait():
    """policies/stairs15 was trained with gait walk_step_surge, the stairs task walks 'walk': with the
    default gait:='' the decoder must take the policy's (as ./nermo up does), so it needs the policy."""
    nodes = {exe: params for _, exe, params in _nodes(ast.parse(LAUNCH.read_text()))}
    assert {"gait", "policy", "terrain"} <= nodes["decoder_node"]
    tree = ast.parse(LAUNCH.read_text())
    decoder = next(c for c in ast.walk(tree) if isinstance(c, ast.Call) and getattr(c.func, "id", None) == "Node"
                   and any(k.arg == "executable" and k.value.value == "decoder_node" for k in c.keywords))
    given = {k.value: ast.unparse(v) for d in ast.walk(decoder) if isinstance(d, ast.Dict) for k, v in zip(d.keys, d.values)
             if isinstance(k, ast.Constant)}
    assert given["policy"] == "arg('policy')" and given["gait"] == "arg('gait')"


def test_launch_file_is_installed_by_setup_py():
    setup = (ROOT / "ros_ws" / "src" / "nermo_policy" / "setup.py").read_text()
    assert "glob('launch/*.launch.py')" in setup
