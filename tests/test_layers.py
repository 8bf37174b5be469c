"""docs/DESIGN.md's one-way data flow, checked on the source: no module imports a higher layer
(imports inside functions included), the model modules load no pymoo, and nothing below
the CLI prints or parses arguments."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "uavobs"

# bottom to top; a module may import its own layer and the ones below it
LAYERS = [
    ("base", {"_io", "_checks", "_plain", "_itae"}),
    ("scenario", {"scenario"}),
    ("model", {"dynamics", "sensing", "estimation", "observability", "barrier", "pcrlb"}),
    ("step problem", {"problems", "problems.step"}),
    ("algorithms", {"algorithms"}),
    ("decision", {"decision"}),
    ("planners", {"planners", "gradient"}),
    ("simulation", {"simulation"}),
    ("metrics", {"metrics"}),
    ("experiments", {"experiments", "gradient_checks"}),
    ("plots", {"plots"}),
    ("commands", {"reproduce", "cli", "__main__"}),
]
MODEL = ["scenario", "dynamics", "sensing", "estimation", "observability", "barrier", "pcrlb"]


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _layer(module: str) -> int | None:
    """Layer index of a module name relative to the package ("" is the package itself)."""
    for i, (_, names) in enumerate(LAYERS):
        if module in names or module.split(".")[0] in names:
            return i
    return None


def _runtime_nodes(tree: ast.AST):
    """Every node of ``tree`` except those under ``if TYPE_CHECKING:`` (annotations only:
    no import at run time, so no dependency of one layer on another)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and getattr(child.test, "id", None) == "TYPE_CHECKING":
                stack.extend(child.orelse)
                continue
            stack.append(child)


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, module relative to the package) of every uavobs import in ``path`` that runs."""
    out = []
    for node in _runtime_nodes(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.level > 0:
            # a relative import, resolved against this module's package
            package = _module_name(path).split(".")
            if path.name != "__init__.py":
                package = package[:-1]
            base = package[: len(package) - (node.level - 1)]
            if node.module:
                out.append((node.lineno, ".".join([*base, node.module])))
            else:
                out += [(node.lineno, ".".join([*base, a.name])) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            if node.module == "uavobs":
                out += [(node.lineno, alias.name) for alias in node.names]
            elif node.module.startswith("uavobs."):
                out.append((node.lineno, node.module.removeprefix("uavobs.")))
        elif isinstance(node, ast.Import):
            out += [
                (node.lineno, a.name.removeprefix("uavobs."))
                for a in node.names
                if a.name.startswith("uavobs.")
            ]
    return out


def test_every_module_has_a_layer():
    modules = [_module_name(p) for p in ROOT.rglob("*.py")]
    unplaced = [m for m in modules if m and _layer(m) is None]
    assert unplaced == [], f"modules without a layer in LAYERS: {unplaced}"


def test_no_module_imports_a_higher_layer():
    upward = []
    for path in sorted(ROOT.rglob("*.py")):
        mod = _module_name(path)
        if not mod:
            continue  # the package's public namespace re-exports from every layer
        here = _layer(mod)
        for line, target in _imports(path):
            if target == "__version__":
                continue  # the package's version string, no code
            there = _layer(target)
            assert there is not None, f"{path.name}:{line} imports unknown module {target}"
            if there > here:
                upward.append(
                    f"{path.relative_to(ROOT)}:{line} ({LAYERS[here][0]}) imports {target} "
                    f"({LAYERS[there][0]})"
                )
    assert upward == []


@pytest.mark.parametrize("module", MODEL)
def test_model_modules_load_no_pymoo(module):
    # the tree under test, not whatever uavobs the interpreter would find (an editable
    # install of another checkout)
    code = (
        f"import sys, uavobs, uavobs.{module}; print(uavobs.__file__); "
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'pymoo', 'casadi', 'matplotlib'}))"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT.parent)}
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env=env,
        cwd=ROOT.parent,
    )
    file, loaded = out.stdout.strip().splitlines()
    assert Path(file).resolve().is_relative_to(ROOT)
    assert loaded == "[]"


def test_nothing_below_the_cli_prints_or_parses_arguments():
    found = []
    for path in sorted(ROOT.rglob("*.py")):
        if _module_name(path) in ("cli", "__main__"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) in ("print", "input"):
                found.append(f"{path.name}:{node.lineno} {node.func.id}()")
            if isinstance(node, ast.Import | ast.ImportFrom):
                names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
                if any(n.split(".")[0] in ("argparse", "getopt", "click") for n in names):
                    found.append(f"{path.name}:{node.lineno} imports an argument parser")
            if isinstance(node, ast.Attribute) and node.attr in ("stdout", "stderr", "argv"):
                if getattr(node.value, "id", None) == "sys":
                    found.append(f"{path.name}:{node.lineno} sys.{node.attr}")
    assert found == []


def test_the_names_design_gives_as_examples_exist():
    # its "Names say what a thing is" habit named `separation_angle`, which uavobs never had
    # (the MOO2 objective is `separation_objective`)
    import importlib
    import re

    design = (ROOT.parent / "docs" / "DESIGN.md").read_text(encoding="utf-8")
    start = design.index("- Names say what a thing is")
    names = re.findall(r"`(\w+)`", design[start : design.index("\n- ", start + 1)])
    names = [n for n in names if "_" in n]
    modules = [_module_name(p) for p in ROOT.rglob("*.py")]
    defined = set()
    for m in modules:
        defined.update(vars(importlib.import_module(f"uavobs.{m}" if m else "uavobs")))
    assert len(names) >= 4 and not [n for n in names if n not in defined], names
