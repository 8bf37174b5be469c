"""Every third-party module the package imports is declared in pyproject.toml.

A fresh-install review found ``moocore`` imported but not declared (pymoo 0.6.1 does not
pull it in); this keeps the declared requirements in step with the code.
"""

from __future__ import annotations

import ast
import importlib.metadata as md
import re
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _imported_top_level_modules() -> set[str]:
    names = set()
    for path in (ROOT / "uavobs").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names.update(a.name.partition(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.partition(".")[0])
    return names - set(sys.stdlib_module_names) - {"uavobs", "__future__"}


def _declared() -> tuple[set[str], set[str]]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]

    def names(reqs):
        return {re.split(r"[\s<>=!~;\[]", r, maxsplit=1)[0].lower() for r in reqs}

    extras = set().union(*(names(v) for v in project["optional-dependencies"].values()))
    return names(project["dependencies"]), extras


def test_every_imported_package_is_declared():
    required, extras = _declared()
    dists = md.packages_distributions()
    allowed = required | extras | ({"distributed"} if "dask" in extras else set())  # dask[..]
    undeclared = {}
    for module in sorted(_imported_top_level_modules()):
        owners = {d.lower() for d in dists.get(module, [module])}
        if not owners & allowed:
            undeclared[module] = sorted(owners)
    assert not undeclared, f"imported but not declared in pyproject.toml: {undeclared}"
    # the sorting kernel imports moocore itself: it must be a requirement, not an extra, and
    # at least 0.1.9: 0.1.7 and 0.1.8 number fronts from 1, and front 0 came out empty
    assert "moocore" in required
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    (spec,) = [r for r in project["dependencies"] if r.startswith("moocore")]
    assert spec == "moocore>=0.1.9"
    from moocore import pareto_rank

    assert pareto_rank([[0.0, 1.0], [1.0, 0.0], [2.0, 2.0]]).tolist() == [0, 0, 1]


def test_version_has_one_source():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert "version" not in project and "version" in project["dynamic"]
    import uavobs

    assert md.version("uavobs") == uavobs.__version__


def test_package_ships_its_py_typed_marker():
    # PEP 561: without the marker a user's type checker ignores the package's annotations
    assert (ROOT / "uavobs" / "py.typed").is_file()
    tool = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]
    assert "py.typed" in tool["setuptools"]["package-data"]["uavobs"]


def test_the_lazy_names_are_listed_and_import_uavobs_stays_light():
    # found by a fresh-install review: `simulate` and `Run`, imported on first use, were
    # missing from dir(uavobs), so tab completion and help() did not offer uavobs.simulate
    import subprocess

    probe = (
        "import sys, uavobs; names = dir(uavobs); "
        "heavy = sorted({m.split('.')[0] for m in sys.modules} & "
        "{'pymoo', 'casadi', 'matplotlib', 'scipy', 'dask', 'distributed', 'pandas', 'joblib'}); "
        "print('simulate' in names, 'Run' in names, 'Scenario' in names, heavy)"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split(maxsplit=3) == ["True", "True", "True", "[]\n"]
