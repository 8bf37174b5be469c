"""Names -> configured algorithms with the paper's settings (Tables 2 and 4).

Population 50 (Table 2) and Tp = 30 iterations after the initial population, i.e. pymoo's
termination ``("n_gen", 31)`` (pymoo counts the initial population as generation 1), for
50 x 31 = 1,550 evaluations per step problem.
"""

from __future__ import annotations

import functools
import inspect
import re
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from pymoo.algorithms.moo.mopso_cd import MOPSO_CD
from pymoo.core.algorithm import Algorithm

from uavobs._checks import check_int, is_integer

__all__ = [
    "ALGORITHMS",
    "ENTRY_POINT_GROUP",
    "PAPER_ALGORITHMS",
    "plugin_source",
    "get_algorithm",
    "default_termination",
    "DEFAULT_POP_SIZE",
    "DEFAULT_N_ITER",
]

DEFAULT_POP_SIZE = 50
DEFAULT_N_ITER = 30


def _ncmowoa(pop_size: int, **kw: Any) -> Algorithm:
    from uavobs.algorithms.ncmowoa import NCMOWOA

    return NCMOWOA(pop_size=pop_size, **kw)


def _mopso(pop_size: int, **kw: Any) -> Algorithm:
    from uavobs.algorithms.mopso import MOPSO

    kw.setdefault("w", 0.45)  # Table 4
    kw.setdefault("c1", 1.2)
    kw.setdefault("c2", 1.2)
    return MOPSO(pop_size=pop_size, **kw)


def _moedo(pop_size: int, **kw: Any) -> Algorithm:
    from uavobs.algorithms.moedo import MOEDO

    return MOEDO(pop_size=pop_size, **kw)


def _nsga2(pop_size: int, **kw: Any) -> Algorithm:
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.operators.crossover.sbx import SBX
    from pymoo.operators.mutation.pm import PM

    # Table 4: crossover 0.9, mutation 0.1 (read as the per-variable probability of PM)
    kw.setdefault("crossover", SBX(prob=0.9, eta=15))
    kw.setdefault("mutation", PM(prob=1.0, prob_var=0.1, eta=20))
    return NSGA2(pop_size=pop_size, **kw)


def _nsga3(pop_size: int, **kw: Any) -> Algorithm:
    from pymoo.algorithms.moo.nsga3 import NSGA3
    from pymoo.operators.mutation.pm import PM
    from pymoo.operators.selection.tournament import TournamentSelection

    from uavobs.algorithms._nsga3 import (
        RegistryNSGA3,
        comp_by_cv_then_random,
        reference_directions,
    )

    # 50 Das-Dennis directions (the project's choice: the paper's Table 4 names none), but
    # never more than the population (pymoo warns for pop_size < number of directions)
    n_dirs = check_int("n_ref_dirs", kw.pop("n_ref_dirs", min(50, pop_size)), 2)
    n_obj = kw.pop("n_obj", None)
    kw.setdefault("mutation", PM(prob=1.0, prob_var=0.1, eta=20))  # Table 4: mutation 0.1
    # pymoo's own tournament, picklable (see comp_by_cv_then_random)
    kw.setdefault("selection", TournamentSelection(func_comp=comp_by_cv_then_random))
    if "ref_dirs" in kw or n_obj is not None:
        kw.setdefault("ref_dirs", reference_directions(2 if n_obj is None else n_obj, n_dirs))
        return NSGA3(pop_size=pop_size, **kw)
    # directions for the problem's own number of objectives, chosen at setup
    return RegistryNSGA3(n_ref_dirs=n_dirs, pop_size=pop_size, **kw)


class _AlgorithmRandomTruncation:
    """Random archive truncation drawn from the algorithm's own generator (seeded)."""

    def __init__(self, algorithm: Algorithm) -> None:
        self.algorithm = algorithm

    def __call__(self, sols, k):
        return self.algorithm.random_state.choice(sols, size=k, replace=False)


class SeededMOPSO_CD(MOPSO_CD):
    """pymoo's MOPSO_CD, made reproducible from its seed (the registry's ``mopso_cd``).

    pymoo 0.6.2 also adds every generation's infills to MOPSO_CD's ``archive`` (it shadows
    ``Algorithm.archive``), and ``Archive.add`` truncates an archive over its size with an
    *unseeded* ``RandomTruncation``; here that truncation draws from the algorithm's
    ``random_state`` instead; and a fresh one pickles (pymoo's stores a local function as
    its ``random_state`` until ``setup``). Nothing else changes. (At module level, so that
    plain ``pickle`` and multiprocessing can send it.)
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        # pymoo 0.6.2 stores default_random_state(seed), a decorator (a local function, so a
        # fresh MOPSO_CD refuses plain pickle), where setup() puts the Generator it uses
        self.random_state = None

    def __repr__(self) -> str:
        return f"SeededMOPSO_CD(pop_size={self.pop_size})"

    def _update_archive(self, pop):
        archive = super()._update_archive(pop)
        archive.truncation = _AlgorithmRandomTruncation(self)
        return archive


def _mopso_cd(pop_size: int, **kw: Any) -> Algorithm:
    algo = SeededMOPSO_CD(pop_size=pop_size, **kw)
    algo.termination = None  # MOPSO_CD.__init__ overrides termination; let minimize set it
    return algo


ALGORITHMS: dict[str, Callable[..., Algorithm]] = {
    "ncmowoa": _ncmowoa,
    "mopso": _mopso,
    "nsga2": _nsga2,
    "moedo": _moedo,
    "nsga3": _nsga3,
    "mopso_cd": _mopso_cd,
}
"""Every registry name; ``mopso_cd`` is pymoo's own MOPSO-CD, kept for reference. The
names of installed plugins (`ENTRY_POINT_GROUP`) follow the built-in ones."""

ENTRY_POINT_GROUP = "uavobs.algorithms"
"""The entry-point group of algorithm plugins: an installed distribution that declares

    [project.entry-points."uavobs.algorithms"]
    myalgo = "mypackage.module:build"

adds the name ``myalgo`` to `ALGORITHMS`, in every process that imports uavobs (a sweep's
workers and the command line included). ``build(pop_size, **options)`` returns a pymoo
``Algorithm``, as the built-in entries do; it is imported at its first use."""

#: names a plugin may not take: the built-in ones, and the CLI's planners other than these
_RESERVED = ("grid", "ipopt", "sqp")
_PLUGINS: dict[str, Any] = {}  # plugin name -> its importlib.metadata EntryPoint


class _Plugin:
    """An entry point's factory, imported at its first call (a picklable module-level
    class: an `ALGORITHMS` value is called in a sweep's workers)."""

    def __init__(self, name: str) -> None:
        self.name = name

    def factory(self) -> Callable[..., Any]:
        ep = _PLUGINS.get(self.name)
        if ep is None:  # unpickled where the plugin is not installed (a remote worker)
            raise ImportError(
                f"algorithm {self.name!r}: no installed plugin of that name (entry-point "
                f"group {ENTRY_POINT_GROUP!r}) in this Python environment"
            )
        try:
            factory = ep.load()
        except Exception as exc:  # an ImportError, or whatever the plugin's import raised
            raise ImportError(
                f"algorithm {self.name!r}: cannot load its plugin {ep.value!r} (entry point "
                f"of {ENTRY_POINT_GROUP!r}): {type(exc).__name__}: {exc}"
            ) from exc
        if not callable(factory):
            raise TypeError(
                f"algorithm {self.name!r}: its plugin {ep.value!r} is a "
                f"{type(factory).__name__}, not a callable build(pop_size, **options)"
            )
        return factory

    def __call__(self, pop_size: int, **kw: Any) -> Algorithm:
        algo = self.factory()(pop_size, **kw)
        if not isinstance(algo, Algorithm):
            raise TypeError(
                f"algorithm {self.name!r}: its plugin {_PLUGINS[self.name].value!r} returned "
                f"a {type(algo).__name__}, not a pymoo Algorithm"
            )
        return algo

    def __reduce__(self) -> tuple[Any, ...]:
        return (_Plugin, (self.name,))


def _add_plugins() -> list[str]:
    """Add the installed plugins of `ENTRY_POINT_GROUP` to `ALGORITHMS` (once, when this module is
    imported); return the names added. A plugin whose name is not a lower-case identifier, or is
    taken by a built-in entry or the CLI's ``grid``, ``ipopt`` and ``sqp``, is left out with a
    warning naming it, and so is a name that two plugins declare (each of them: a name never
    changes meaning with what else is installed). Entry points that cannot be
    read (a malformed ``entry_points.txt`` of any installed distribution) leave the
    built-in names alone, with a warning: importing the registry never fails for them."""
    from importlib.metadata import entry_points

    try:
        found = sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: (e.name, e.value))
    except Exception as exc:  # importlib.metadata's parse of another distribution's file
        warnings.warn(
            f"uavobs: algorithm plugins not read ({ENTRY_POINT_GROUP!r} entry points): "
            f"{type(exc).__name__}: {exc}",
            RuntimeWarning,
            stacklevel=2,
        )
        return []
    claims: dict[str, list[str]] = {}
    for ep in found:
        if ep.value not in claims.setdefault(ep.name, []):
            claims[ep.name].append(ep.value)
    added: list[str] = []
    warned: set[tuple[str, str]] = set()
    for ep in found:
        name = ep.name
        if name in _PLUGINS and _PLUGINS[name].value == ep.value:
            continue  # the same plugin seen twice (one distribution on two paths)
        others = [v for v in claims[name] if v != ep.value]
        if not re.fullmatch(r"[a-z][a-z0-9_]*", name):
            why = "is not a lower-case identifier ([a-z][a-z0-9_]*)"
        elif name in _RESERVED or (name in ALGORITHMS and name not in _PLUGINS):
            why = "is a built-in name"
        elif name in _PLUGINS:
            why = f"is also the plugin {_PLUGINS[name].value!r}"
        elif others:  # neither wins: which one did would depend on what else is installed
            why = f"is also declared by the plugin(s) {', '.join(map(repr, others))}"
        else:
            _PLUGINS[name] = ep
            ALGORITHMS[name] = _Plugin(name)
            added.append(name)
            continue
        if (name, ep.value) in warned:
            continue
        warned.add((name, ep.value))
        warnings.warn(
            f"uavobs: algorithm plugin {name!r} ({ep.value!r}) ignored: its name {why}",
            RuntimeWarning,
            stacklevel=2,
        )
    return added


def plugin_source(name: str) -> dict[str, Any] | None:
    """For a plugin's name, its entry point and the distribution that declares it (name
    and version, for the run record); None for a built-in name."""
    ep = _PLUGINS.get(name)
    if ep is None:
        return None
    dist = getattr(ep, "dist", None)
    return {
        "entry_point": ep.value,
        "distribution": None if dist is None else dist.name,
        "version": None if dist is None else dist.version,
    }


#: the built-in names whose classes take ``n_iter`` = Tp, the schedule's horizon
_HORIZON_NAMES = ("ncmowoa", "mopso", "moedo")

PAPER_ALGORITHMS = ("ncmowoa", "mopso", "nsga2", "moedo", "nsga3")
"""The five algorithms of the paper's Table 5, in its order."""

_add_plugins()


def get_algorithm(name: str, pop_size: int = DEFAULT_POP_SIZE, **overrides: Any) -> Algorithm:
    """A fresh, configured algorithm by registry name; ``overrides`` go to its constructor.

    Names: ncmowoa, mopso, nsga2, moedo, nsga3, mopso_cd, and those of installed plugins
    (`ENTRY_POINT_GROUP`). The algorithm comes with the
    paper's 30 iterations as its termination (`default_termination()`, ``("n_gen", 31)``),
    so ``minimize(problem, get_algorithm("ncmowoa"), seed=1)`` runs them; with an
    explicit ``n_iter=Tp`` (ncmowoa, mopso, moedo) and no termination it is ``("n_gen",
    Tp + 1)`` instead, as the classes' own rule; ``minimize``'s
    own termination argument, if given, wins, and an override ``termination=`` replaces
    it for every name (pymoo's NSGA2 constructor would replace it by its default;
    ``termination=None`` asks for pymoo's default convergence test, which NCMOWOA, MOPSO
    and MOEDO refuse for want of a horizon; with ``n_iter=Tp`` they read it as their
    constructors do, as no termination: ``("n_gen", Tp + 1)``). ``pop_size`` must be at
    least 4 here (as a Scenario's population; the classes themselves take smaller ones).
    Unknown options and non-boolean values of boolean options are a ValueError;
    ``eliminate_duplicates`` may also be a pymoo ``DuplicateElimination``, which NSGA-II
    takes as it is and NCMOWOA and MOEDO only as pymoo's exact-copy defaults (another one
    is their TypeError).
    """
    if not isinstance(name, str) or name.lower() not in ALGORITHMS:
        raise ValueError(f"algorithm: must be one of {', '.join(ALGORITHMS)}, got {name!r}")
    check_int("pop_size", pop_size, 4)
    name = name.lower()
    entry = ALGORITHMS[name]
    plugin = isinstance(entry, _Plugin)
    given = dict(overrides)
    if overrides and not plugin:
        _check_overrides(name, overrides)
    if given and plugin:
        _check_builder_options(name, given)  # a builder without **options: before its call
    # an explicit Tp: the class's own rule, ("n_gen", Tp + 1), for no termination or None
    # (the paper's 30 would run Tp's schedule to its end and on, at a = 0 for NCMOWOA, without
    # mutation for MOPSO, at d = 0 for MOEDO; pymoo's default test up to its 1000-generation
    # cap); set once the constructor has checked the value
    horizon = name in _HORIZON_NAMES and given.get("n_iter") is not None
    termination = overrides.pop("termination", None if horizon else default_termination())
    try:
        algo = entry(int(pop_size), **overrides)
    except Exception as exc:
        if given and plugin:  # the plugin's own error, of options checked only after it
            exc.add_note(
                f"algorithm {name!r}: its plugin {_PLUGINS[name].value!r} failed to build "
                f"with the option(s) {', '.join(sorted(given))}"
            )
        raise
    if given and plugin:
        # a plugin's options are checked against the class its builder gave for them: a
        # builder may need an option of its own (no default), so it cannot be built bare
        _check_overrides(name, given, type(algo))
    # set here, not given to the constructor: pymoo's NSGA2 (and so NSGA3 and MOPSO_CD)
    # overwrite a termination given to it with their default one; ``setup`` reads this
    if termination is None and horizon:
        termination = default_termination(int(given["n_iter"]))
    algo.termination = termination
    return algo


def _check_builder_options(name: str, overrides: dict[str, Any]) -> None:
    """ValueError naming an option a plugin's builder cannot take, when it takes no
    ``**options`` (its signature is all it takes: checked without running it, as the
    built-in names' options are; one with ``**options`` is checked after building)."""
    options, takes_any = _builder_options(_Plugin(name).factory())
    if takes_any:
        return
    names = {*options, "termination"}  # termination: get_algorithm's own, set on the algorithm
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise ValueError(
            f"{name}: unknown option(s) {', '.join(unknown)}; options are "
            f"{', '.join(sorted(names))}"
        )


def _builder_options(factory: Callable[..., Any]) -> tuple[dict[str, Any], bool]:
    """A plugin builder's own options, name -> default (its keyword-able parameters after
    the population size), and whether it also takes ``**options``."""
    params = list(inspect.signature(factory).parameters.values())[1:]
    options = {
        p.name: p.default for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
    }
    return options, any(p.kind is p.VAR_KEYWORD for p in params)


#: options the registry's own builders take besides the constructors' parameters
_BUILDER_OPTIONS: dict[str, dict[str, Any]] = {"nsga3": {"n_obj": None, "n_ref_dirs": 50}}


# bounded: a key holds the class built, and a plugin may build a class per call
@functools.lru_cache(maxsize=64)
def _parameters(name: str, klass: type | None = None) -> dict[str, tuple[Any, bool]]:
    """Keyword parameter -> (default, defined by uavobs) of every ``__init__`` along the
    registry class's MRO (pymoo's ``Algorithm`` swallows unknown keywords in ``**kwargs``,
    so a misspelt option would otherwise be ignored without a word); ``klass``, the class
    built (a plugin's), instead of the class ``name`` builds without options."""
    params = {k: (v, True) for k, v in _BUILDER_OPTIONS.get(name, {}).items()}
    entry = ALGORITHMS[name]
    if isinstance(entry, _Plugin):  # a plugin's builder takes options of its own too
        for key, default in _builder_options(entry.factory())[0].items():
            params.setdefault(key, (default, False))
    for base in (type(entry(DEFAULT_POP_SIZE)) if klass is None else klass).__mro__:
        init = base.__dict__.get("__init__")
        if init is None or base is object:
            continue
        ours = base.__module__.startswith("uavobs")
        for p in inspect.signature(init).parameters.values():
            if p.name != "self" and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY):
                params.setdefault(p.name, (p.default, ours))
    params.pop("pop_size", None)  # get_algorithm's own argument
    return params


def _check_overrides(name: str, overrides: dict[str, Any], klass: type | None = None) -> None:
    """ValueError naming an option ``name``'s constructor does not take, or a non-boolean
    value for a boolean option (``eliminate_duplicates`` may also be one of pymoo's
    duplicate-elimination objects)."""
    from pymoo.core.duplicate import DuplicateElimination

    params = _parameters(name, klass)
    unknown = sorted(set(overrides) - set(params))
    if unknown:
        raise ValueError(
            f"{name}: unknown option(s) {', '.join(unknown)}; options are "
            f"{', '.join(sorted(params))}"
        )
    for key, value in overrides.items():
        default, _ = params[key]
        if key == "eliminate_duplicates":
            if not isinstance(value, bool | np.bool_ | DuplicateElimination):
                raise ValueError(
                    f"{key}: must be true or false (or a pymoo DuplicateElimination), got {value!r}"
                )
        elif isinstance(default, bool) and not isinstance(value, bool | np.bool_):
            raise ValueError(f"{key}: must be true or false, got {value!r}")


def default_termination(n_iter: int = DEFAULT_N_ITER) -> tuple[str, int]:
    """pymoo termination for Tp iterations after the initial population: ("n_gen", Tp + 1)."""
    if not is_integer(n_iter) or n_iter < 1:
        raise ValueError(f"n_iter: must be an integer >= 1, got {n_iter!r}")
    return ("n_gen", int(n_iter) + 1)
