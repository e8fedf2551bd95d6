"""The workspace is a normal colcon workspace: `ros2 run` would find every console script,
and `./nermo run` behaves like it, with one-line errors for bad input."""
import ast
import re
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "ros_ws" / "src"
INSTALL = ROOT / "ros_ws" / "install"
PYTHON_PACKAGES = ["nermo_sim", "nermo_perception", "nermo_policy"]


def console_scripts(setup_py: Path) -> list[str]:
    """Names of the console scripts declared in a setup.py, read from its syntax tree."""
    tree = ast.parse(setup_py.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == "console_scripts":
                    return [ast.literal_eval(e).split("=")[0].strip() for e in value.elts]
    return []


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_console_scripts_installed_where_ros2_run_looks(package):
    scripts = console_scripts(SRC / package / "setup.py")
    assert scripts, f"{package}/setup.py declares no console scripts"
    for name in scripts:
        path = INSTALL / package / "lib" / package / name
        assert path.is_file(), f"{path} missing: `ros2 run {package} {name}` would fail"
        assert os.access(path, os.X_OK), f"{path} is not executable"


@pytest.mark.parametrize("package", PYTHON_PACKAGES + ["nermo_msgs"])
def test_package_registered_in_ament_index(package):
    marker = INSTALL / package / "share" / "ament_index" / "resource_index" / "packages" / package
    assert marker.exists()
    assert (INSTALL / package / "share" / package / "package.xml").is_file()


def nermo(*args, timeout=60):
    return subprocess.run([str(ROOT / "nermo"), *args], capture_output=True, text=True, timeout=timeout)


def test_run_unknown_package_names_what_exists():
    r = nermo("run", "no_such_pkg", "sim_node")
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "no_such_pkg" in lines[0] and "nermo_sim" in lines[0] and "nermo_policy" in lines[0]


@pytest.mark.parametrize("args", [(), ("nermo_sim",)])
def test_run_without_package_and_executable_is_an_error(args):
    r = nermo("run", *args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "need PACKAGE and EXECUTABLE" in lines[0] and "nermo_sim" in lines[0], r.stderr


def test_run_unknown_executable_names_what_exists():
    r = nermo("run", "nermo_policy", "no_such_node")
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "no_such_node" in lines[0] and "decoder_node" in lines[0] and "policy_node" in lines[0]


def test_help_lists_verbs():
    """Every verb module in nermo_cli/commands is listed with its one-line help."""
    import importlib
    import pkgutil
    from nermo_cli import commands
    r = nermo("--help")
    assert r.returncode == 0
    verbs = [m.name for m in pkgutil.iter_modules(commands.__path__) if not m.name.startswith("_")]
    assert {"run", "up", "train", "eval", "video", "demo"} <= set(verbs)
    for name in verbs:
        module = importlib.import_module(f"nermo_cli.commands.{name}")
        verb = getattr(module, "VERB", name)
        assert re.search(rf"^\s+{re.escape(verb)}\s+{re.escape(module.HELP[:20])}", r.stdout, re.M), (verb, r.stdout)


def test_readme_results_tables_are_the_committed_results():
    """The README shows the results tables that `./nermo eval --summary results/*.json` makes
    (results/make_results.sh copies them in with --readme); a table edited by hand, or a result
    file re-run without the copy, fails here."""
    from nermo_policy import evaluate as ev
    files = sorted(str(p) for p in (ROOT / "results").glob("*.json"))
    blocks = ev.readme_blocks(ev.load_results(files, protocol_only=True))
    readme = (ROOT / "README.md").read_text()
    generated = (ROOT / "results" / "README.md").read_text()
    for name, body in blocks.items():
        assert body and body in generated, f"results/README.md is not what --summary makes of results/*.json ({name})"
        assert ev.read_marked_block(readme, name, "README.md") == body, f"README.md's {name} differs from results/*.json"


MARKDOWN_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def github_anchor(heading: str) -> str:
    """The anchor GitHub gives a heading: lower case, punctuation but '-' and '_' dropped,
    spaces to '-'."""
    text = re.sub(r"[`*]", "", heading.strip().lower())
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def markdown_files() -> list[Path]:
    files = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "results").rglob("*.md")),
             *sorted((ROOT / "policies").rglob("*.md")), *sorted(SRC.rglob("*.md")), *sorted((ROOT / "docker").glob("*.md"))]
    return [f for f in files if f.is_file()]


def test_every_relative_link_in_the_docs_resolves():
    """Every relative link and image in the README, docs/, results/, policies/ and ros_ws/src
    names a file that exists, and a '#anchor' into a markdown file names one of its headings:
    a doc moved or renamed without its links fails here."""
    broken = []
    for md in markdown_files():
        text = md.read_text()
        text = re.sub(r"```.*?```", "", text, flags=re.S)          # code blocks are not links
        for target in MARKDOWN_LINK.findall(text):
            if re.match(r"[a-z][a-z0-9+.-]*:", target):             # http:, https:, mailto:
                continue
            path, _, anchor = target.partition("#")
            dest = (md.parent / path).resolve() if path else md
            where = f"{md.relative_to(ROOT)}: ({target})"
            if not dest.exists():
                broken.append(f"{where}: no such file")
            elif anchor and dest.suffix == ".md":
                headings = re.findall(r"^#+ (.+)$", re.sub(r"```.*?```", "", dest.read_text(), flags=re.S), flags=re.M)
                if anchor not in {github_anchor(h) for h in headings}:
                    broken.append(f"{where}: no heading gives #{anchor}")
    assert not broken, "broken links:\n" + "\n".join(broken)


def setup_keyword(setup_py: Path, name: str):
    """The literal value of keyword `name` in a setup.py's setup(...) call (None if absent)."""
    for node in ast.walk(ast.parse(setup_py.read_text())):
        if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "setup":
            for kw in node.keywords:
                if kw.arg == name:
                    return ast.literal_eval(kw.value)
    return None


@pytest.mark.parametrize("package", PYTHON_PACKAGES + ["nermo_msgs"])
def test_colcon_test_runs_each_packages_pytest_files(package):
    """`colcon test` runs pytest in an ament_python package only if setup.py names pytest under
    extras_require['test'] (else it falls back to unittest, which finds none of these tests), and in
    an ament_cmake package only through an ament_add_pytest_test of its test/ folder."""
    assert list((SRC / package / "test").glob("test_*.py")), package
    if package == "nermo_msgs":
        cmake = (SRC / package / "CMakeLists.txt").read_text()
        assert re.search(r"if\(BUILD_TESTING\)[^}]*ament_add_pytest_test\(\w+ test\b", cmake, re.S), cmake
        assert "<test_depend>ament_cmake_pytest</test_depend>" in (SRC / package / "package.xml").read_text()
    else:
        extras = setup_keyword(SRC / package / "setup.py", "extras_require") or {}
        assert "pytest" in extras.get("test", []), f"{package}/setup.py: extras_require={extras!r}"


def test_plateau_table_is_what_the_tool_makes_of_the_shipped_monitors(monkeypatch):
    """results/plateau.md holds the table `python -m nermo_policy.plateau ... --markdown` prints
    for the shipped chains (results/make_results.sh writes it): a newly shipped stage, or an edit
    by hand, without the table re-made fails here."""
    from nermo_policy import plateau
    from nermo_policy.curves import run_pool
    script = (ROOT / "results" / "make_results.sh").read_text()
    policies = re.search(r"python -m nermo_policy\.plateau ((?:policies/\w+ ?|\\\s*)+)--markdown", script)
    assert policies, "make_results.sh no longer makes results/plateau.md"
    names = policies.group(1).replace("\\", " ").split()
    monkeypatch.chdir(ROOT)                        # the chains' init_from are relative to the repository
    pool = run_pool(names)                         # what the tool searches by default
    reports = {Path(n).name: plateau.stages(n, pool=pool) for n in names}
    assert plateau.table(reports, markdown=True) in (ROOT / "results" / "plateau.md").read_text()
