"""Python object hygiene of the public API: pickling, copies, repr and equality (a review
of how multiprocessing, dask and notebook users handle the objects)."""

import copy
import pickle
import re
import sys

import numpy as np
import pytest
from pymoo.optimize import minimize
from pymoo.problems import get_problem

from uavobs import Scenario, simulate
from uavobs.algorithms import MOEDO, MOPSO, NCMOWOA, get_algorithm
from uavobs.decision import TopsisCritic
from uavobs.gradient import GradientPlanner
from uavobs.planners import GridPlanner, ParetoPlanner
from uavobs.problems import StepProblem


def test_the_registry_nsga3_pickles_plainly_and_runs_the_same():
    # pymoo 0.6.2's tournament comparison of NSGA-III is a local function (its
    # default_random_state decorator): plain pickle, and so multiprocessing, refused it
    problem = get_problem("zdt1")
    algo = get_algorithm("nsga3", pop_size=20)
    twin = pickle.loads(pickle.dumps(algo))
    a = minimize(problem, algo, ("n_gen", 8), seed=1)
    b = minimize(problem, twin, ("n_gen", 8), seed=1)
    np.testing.assert_array_equal(a.F, b.F)
    # the same draws as pymoo's own NSGA-III with the registry's settings
    from pymoo.algorithms.moo.nsga3 import NSGA3
    from pymoo.operators.mutation.pm import PM

    from uavobs.algorithms._nsga3 import reference_directions

    own = NSGA3(
        pop_size=20,
        ref_dirs=reference_directions(2, 20),
        mutation=PM(prob=1.0, prob_var=0.1, eta=20),
    )
    np.testing.assert_array_equal(minimize(problem, own, ("n_gen", 8), seed=1).F, a.F)
    mid = get_algorithm("nsga3", pop_size=20)
    mid.setup(problem, termination=("n_gen", 8), seed=1)
    for _ in range(3):
        mid.next()
    rest = pickle.loads(pickle.dumps(mid))
    while rest.has_next():
        rest.next()
    np.testing.assert_array_equal(rest.result().F, a.F)


def test_reprs_name_the_settings_without_memory_addresses():
    sc = Scenario.paper()
    problem = StepProblem(sc, [100.0, 50.0], 0.3, [280.0, 280.0], seed=0)
    cases = {
        NCMOWOA(): "NCMOWOA()",
        NCMOWOA(pop_size=20, spiral_q=0.5): "NCMOWOA(pop_size=20, spiral_q=0.5)",
        MOEDO(variant="matlab"): "MOEDO(variant='matlab')",
        TopsisCritic(): "TopsisCritic()",
        GridPlanner(
            "moo2", n=21
        ): "GridPlanner(objective='separation', n=21, decision=TopsisCritic())",
        ParetoPlanner("mopso", objective="moo2"): (
            "ParetoPlanner(algorithm='mopso', objective='separation', decision=TopsisCritic())"
        ),
    }
    for obj, text in cases.items():
        assert repr(obj) == text
    for obj in (
        MOPSO(w=0.3),
        GradientPlanner("moo1", starts=(0.1,)),
        problem,
        problem.observability,
        get_algorithm("nsga3"),
        get_algorithm("mopso_cd"),
    ):
        text = repr(obj)
        assert len(text) < 600 and not re.search(r"0x[0-9a-f]{6,}", text), text
    assert repr(MOPSO(w=0.3)).startswith("MOPSO(w=0.3")
    assert "heading=0.3" in repr(problem)
    assert repr(get_algorithm("nsga3", pop_size=30)) == "RegistryNSGA3(n_ref_dirs=30, pop_size=30)"


def test_value_objects_holding_arrays_compare_by_identity_without_raising():
    sc = Scenario.paper()
    run = simulate(sc, GridPlanner("moo2", n=5), seed=0, steps=3)
    state = run.state(1)
    plan = GridPlanner("moo2", n=5).plan(state)
    for obj in (run, state, plan, state.problem("moo2").samples):
        twin = copy.deepcopy(obj)
        assert obj == obj and obj != twin  # raised "truth value of an array is ambiguous"
    assert len({state, copy.copy(state)}) == 2  # hashable (frozen), by identity


def test_gradient_starts_take_a_numpy_vector():
    assert GradientPlanner(starts=np.array([0.1, -0.1])).starts == (0.1, -0.1)
    with pytest.raises(ValueError, match="starts: must be an integer in"):
        GradientPlanner(starts=np.array([[0.1]]))


# ---------------------------------------------------------------------------------------------
# docstrings against the signatures and the package (a mechanical review of the public API)
# ---------------------------------------------------------------------------------------------


def _public_api():
    """(where, object, docstring, signature or None, module, class or None) of every public
    module, function, class and method of uavobs (each module's ``__all__``, else its
    non-underscore names defined in uavobs)."""
    import builtins
    import importlib
    import inspect
    import pkgutil

    import uavobs

    names = ["uavobs"]
    for pkg in ("uavobs", "uavobs.algorithms", "uavobs.problems"):
        path = importlib.import_module(pkg).__path__
        names += [m.name for m in pkgutil.iter_modules(path, pkg + ".")]
    modules = [
        importlib.import_module(n) for n in sorted(set(names)) if not n.split(".")[-1][0] == "_"
    ]
    assert builtins and uavobs  # (imported for the callers' resolution)

    def sig(obj):
        try:
            return inspect.signature(obj)
        except (TypeError, ValueError):
            return None

    seen = set()
    for mod in modules:
        yield mod.__name__, mod, mod.__doc__, None, mod, None
        public = getattr(mod, "__all__", [n for n in vars(mod) if not n.startswith("_")])
        for name in public:
            obj = getattr(mod, name)
            home = getattr(obj, "__module__", None) or ""
            if id(obj) in seen or not home.startswith("uavobs") or not callable(obj):
                continue
            seen.add(id(obj))
            where, home = f"{mod.__name__}.{name}", sys.modules[home]
            if inspect.isclass(obj):
                init = obj.__dict__.get("__init__")
                doc = (obj.__doc__ or "") + "\n" + ((init and init.__doc__) or "")
                yield where, obj, doc, sig(obj), home, obj
                for attr, value in vars(obj).items():
                    fn = value.__func__ if isinstance(value, staticmethod | classmethod) else value
                    if attr.startswith("_") or not (
                        inspect.isfunction(fn) or isinstance(fn, property)
                    ):
                        continue
                    target = fn.fget if isinstance(fn, property) else fn
                    s = None if isinstance(fn, property) else sig(getattr(obj, attr))
                    yield f"{where}.{attr}", target, fn.__doc__, s, home, obj
            elif inspect.isfunction(obj):
                yield where, obj, obj.__doc__, sig(obj), home, None


_PARAM_DEFAULT = re.compile(r"``(\w+)=([^`]+)``,?\s*\(?(?:the |is the )?default\b")
_ENTRY_DEFAULT = re.compile(
    r"(``?[^`]+``?|\"[^\"]*\"|'[^']*'|\b(?:True|False|None)\b|-?\d[\d.e+-]*)\s*"
    r"\((?:the )?default(?:[),:;]|, )"
)


def _parameter_entries(doc: str, params) -> dict[str, str]:
    """The text of each ``Args:``/``Parameters`` entry of ``doc`` that names a parameter."""
    entries, current, indent = {}, None, None
    for line in doc.expandtabs().splitlines():
        text, ind = line.strip(), len(line) - len(line.lstrip())
        m = re.match(r"^\**(\w+)(?::\s|:$|$)", text)
        name = m.group(1) if m else None
        if name in params and (indent is None or ind <= indent):
            current, indent = name, ind
            entries[name] = text[m.end() :]
        elif current is not None and text and ind <= indent:
            current = None
        elif current is not None:
            entries[current] += " " + text
    return entries


def test_the_defaults_docstrings_state_are_the_signatures():
    # "``infeasible_repository="min_cv"``, the default", "leader_feasibility_first: ... True
    # (default)": a docstring saying another default than the signature is a wrong document
    import ast

    checked, wrong = 0, []
    for where, _, doc, signature, _, _ in _public_api():
        if not doc or signature is None:
            continue
        params = signature.parameters
        found = [(m.group(1), m.group(2)) for m in _PARAM_DEFAULT.finditer(doc)]
        for name, text in _parameter_entries(doc, set(params)).items():
            found += [(name, m.group(1).strip("`")) for m in _ENTRY_DEFAULT.finditer(text)]
        for name, text in found:
            if name not in params:
                continue
            try:
                value = ast.literal_eval(text.strip())
            except (ValueError, SyntaxError):
                continue  # a name (``pop_size``), not a literal
            checked += 1
            if value != params[name].default:
                wrong.append(f"{where}: {name} documented {value!r}, is {params[name].default!r}")
    assert checked >= 10 and not wrong, wrong


def _resolves(text: str, module, cls) -> bool:
    """Whether a `cross-reference` resolves: from the class, its module, any uavobs module
    (by its globals or its short name), builtins, or as an importable dotted path."""
    import builtins
    import importlib

    head, *rest = text.split(".")
    starts = [cls, module, builtins] + [m for n, m in sys.modules.items() if n.startswith("uavobs")]
    for start in (s for s in starts if s is not None):
        if start.__name__.split(".")[-1] == head and not isinstance(start, type):
            obj = start
        elif hasattr(start, head):
            obj = getattr(start, head)
        else:
            continue
        for part in rest:
            fields = getattr(obj, "__dataclass_fields__", {})
            if not hasattr(obj, part) and part not in fields:
                break
            obj = getattr(obj, part, None)
        else:
            return True
    parts = text.split(".")
    for i in range(len(parts), 0, -1):  # an absolute path (concurrent.futures.BrokenExecutor)
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for part in parts[i:]:
            if not hasattr(obj, part):
                return False
            obj = getattr(obj, part)
        return True
    return False


def test_docstring_cross_references_resolve():
    # a `Name`, `module.function` or `Class.method` reference that names nothing is a
    # function renamed or removed without its documentation
    ref = re.compile(r"(?<![`\w])`([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*)(?:\(\))?`(?!`)")
    checked, broken = 0, []
    for where, _, doc, signature, module, cls in _public_api():
        for m in ref.finditer(doc or ""):
            name = m.group(1)
            checked += 1
            if signature is not None and name in signature.parameters:
                continue
            if not _resolves(name, module, cls):
                broken.append(f"{where}: `{name}`")
    assert checked >= 100 and not broken, broken


def test_dotted_uavobs_names_in_the_docs_resolve():
    # README.md, docs/DESIGN.md and every docstring: uavobs.module.Name must exist
    import importlib
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    texts = {p: p.read_text(encoding="utf-8") for p in root.joinpath("uavobs").rglob("*.py")}
    texts.update(
        {
            p: p.read_text(encoding="utf-8")
            for p in (root / "README.md", root / "docs" / "DESIGN.md")
        }
    )
    broken = []
    for path, text in texts.items():
        for m in re.finditer(r"(?<![\w./\"])(uavobs(?:\.[A-Za-z_]\w*)+)", text):
            parts = m.group(1).split(".")
            for i in range(len(parts), 0, -1):
                try:
                    obj = importlib.import_module(".".join(parts[:i]))
                except ImportError:
                    continue
                for p in parts[i:]:
                    if not hasattr(obj, p) and p not in getattr(obj, "__dataclass_fields__", {}):
                        broken.append(f"{path.name}: {m.group(1)}")
                        break
                    obj = getattr(obj, p, None)
                break
    assert not broken, broken
