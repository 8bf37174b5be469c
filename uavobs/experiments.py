"""Sweeps: scenarios x planners x seeds, in local worker processes or on a dask cluster.

Each cell is one closed-loop run, saved as its own result file (``Run.save``, atomic), so a
sweep killed part-way and started again recomputes only the missing cells. A cell's result
depends only on its scenario, planner spec and seed: the same seed gives identical numerical
results (not timings) whichever backend and worker ran it, on the same CPU model (numpy's
SIMD code paths and IPOPT's rounding may differ between CPU models). A saved cell is reused
whatever uavobs version computed it: after a change that moves results, sweep into a fresh
folder.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import json
import math
import os
import re
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from uavobs._checks import check_int, check_real
from uavobs._io import check_not_folders
from uavobs.scenario import Scenario

if TYPE_CHECKING:
    from uavobs.planners import Planner
    from uavobs.simulation import Run

__all__ = [
    "Cell",
    "make_planner",
    "cells_for",
    "compute_cell",
    "run_cell",
    "run_sweep",
    "cell_path",
    "load_results",
]


KEY_SEPARATOR = "__"
"""Joins the scenario name, planner name, seed and steps in `Cell.key`; a name may not hold it."""

MAX_STEPS = 1_000_000
"""Largest ``steps`` (as ``simulate`` takes)."""

MAX_KEY_BYTES = 236
"""Longest `Cell.key`: a file name holds 255 bytes, and the temporary file a result is
written through (".<key>.json.<8 random>.tmp", `uavobs._io`) adds 19 to the key."""

MAX_JOBS = 256
"""Largest ``jobs`` of `run_sweep` (as the CLI's ``--jobs``)."""

_SCHEDULER = re.compile(r"(?:tcp://)?(\[[0-9A-Fa-f:.]+\]|[^\s/:\[\]]+):(\d+)")
"""A dask scheduler address host:port or tcp://host:port (the CLI's ``--scheduler`` form, whose
tcp:// is dask's default), the host a name, an IPv4 address or a bracketed IPv6 address."""


def _int_in(name: str, value: Any, low: int, high: float, allowed: str) -> int:
    """``value`` as an int in [low, high] (`check_int`'s rule: no bool, no float, even 1.0),
    else a ValueError "<name>: must be <allowed>, got <value>"."""
    try:
        v = check_int(name, value, low)
    except (TypeError, ValueError):
        v = None
    if v is None or v > high:
        raise ValueError(f"{name}: must be {allowed}, got {value!r}")
    return v


RUN_OPTIONS = ("filter", "initial_estimate")
"""Spec keys that go to ``simulate`` instead of the planner (estimator and filter start)."""


def _split_spec(spec: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(planner keys, ``simulate`` options) of a planner spec (a mapping, or its (key,
    value) pairs); a TypeError saying what a spec is for anything else (a name such as
    "grid" or None gave dict()'s "dictionary update sequence element #0 has length 1")."""
    try:
        if isinstance(spec, str | bytes):
            raise TypeError
        spec = dict(spec)
    except (TypeError, ValueError):
        raise TypeError(
            "planner spec: must be a mapping of planner options, e.g. {'kind': 'grid', "
            f"'objective': 'mmd'}}, got {type(spec).__name__} {spec!r}"
        ) from None
    return spec, {k: spec.pop(k) for k in RUN_OPTIONS if k in spec}


BUILT_IN_KINDS = {"pareto": "ParetoPlanner", "grid": "GridPlanner", "gradient": "GradientPlanner"}
"""Spec ``kind`` names of the built-in planners (`uavobs.planners`)."""


def _planner_class(kind: Any) -> type:
    """The planner class a spec's ``kind`` names: a built-in name, a class, or "module:Class"."""
    import importlib
    import inspect

    from uavobs import planners

    if isinstance(kind, str) and kind in BUILT_IN_KINDS:
        return getattr(planners, BUILT_IN_KINDS[kind])  # GradientPlanner (CasADi) only if asked
    cls: Any  # a class, or a module on the way to one ("module:Class")
    if inspect.isclass(kind):
        cls = kind
    elif isinstance(kind, str) and re.fullmatch(r"[\w.]+:[\w.]+", kind):
        module, _, qualname = kind.partition(":")
        try:
            cls = importlib.import_module(module)
            for part in qualname.split("."):
                cls = getattr(cls, part)
        except (ImportError, AttributeError) as exc:
            raise ValueError(f"planner kind: cannot import {kind!r} ({exc})") from None
        if not inspect.isclass(cls):
            raise ValueError(f"planner kind: {kind!r} is not a class")
    else:
        raise ValueError(
            "planner kind: must be pareto, grid, gradient, a planner class or "
            f"'module:Class', got {kind!r}"
        )
    missing = [m for m in ("plan", "describe") if not callable(getattr(cls, m, None))]
    if missing:
        raise ValueError(
            f"planner kind: {cls.__qualname__} has no {' or '.join(missing)} method "
            "(a planner needs plan(state) -> Plan and describe() -> dict)"
        )
    return cls


def make_planner(spec: Mapping[str, Any]) -> Planner:
    """Build a planner from a plain, picklable spec dict.

    ``{"kind": "pareto", "algorithm": "ncmowoa", "objective": "mmd", ...}``,
    ``{"kind": "grid", "objective": "mmd", "n": 101}`` or
    ``{"kind": "gradient", "objective": "separation", ...}``; or your own planner (any class
    with ``plan(state) -> Plan`` and ``describe() -> dict``) as ``{"kind": MyPlanner, ...}``
    or, importable in every worker, ``{"kind": "mypackage.planners:MyPlanner", ...}``. The
    other keys go to the planner's constructor, except `RUN_OPTIONS` ("filter": "ukf",
    "initial_estimate": "random"), which `run_cell` passes to ``simulate``. A key no
    constructor takes is a ValueError naming it (a constructor with ``**kwargs`` takes any).
    Without ``"kind"`` the spec is a ``"pareto"`` one.
    """
    import inspect

    spec = _split_spec(spec)[0]
    kind = spec.pop("kind", "pareto")
    cls = _planner_class(kind)
    params = inspect.signature(cls).parameters
    if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        unknown = sorted(set(spec) - set(params))
        if unknown:
            name = kind if isinstance(kind, str) else cls.__qualname__
            raise ValueError(
                f"planner spec: {', '.join(map(repr, unknown))} not an option of the {name} "
                f"planner; options: {', '.join(sorted(set(params) | {'kind', *RUN_OPTIONS}))}"
            )
    return cls(**spec)


@dataclass(frozen=True, eq=False)
class Cell:
    """One run of a sweep: a named scenario, a named planner spec and a seed.

    The cell owns a deep copy of its planner spec, made when it is built (`cells_for` makes
    one per planner, shared by its seeds' cells and never changed: a run works on a copy of
    its own), and its `fingerprint` is computed then: editing the spec objects it was built
    from, or a run that changes an object in the spec (a pymoo callback collecting data),
    changes neither the cell nor whether its saved result is recognised. Two cells are equal
    (and hash alike) when their names, seed, steps and fingerprint are. Its `key` has at
    most `MAX_KEY_BYTES` bytes.
    """

    scenario_name: str
    scenario: Scenario
    planner_name: str
    planner: tuple[tuple[str, Any], ...]
    seed: int
    steps: int | None = None
    if TYPE_CHECKING:  # set in __post_init__ / _built; no field at run time
        _fingerprint: str = field(init=False, repr=False)

    def __post_init__(self) -> None:
        _check_key_length(self)
        object.__setattr__(self, "planner", _spec_copy(self.planner, self.planner_name))
        object.__setattr__(self, "_fingerprint", self._compute_fingerprint())

    @classmethod
    def _built(
        cls,
        scenario_name: str,
        scenario: Scenario,
        planner_name: str,
        planner: tuple[tuple[str, Any], ...],
        seed: int,
        steps: int | None,
        texts: tuple[str, str],
    ) -> Cell:
        """A cell from a spec copy made for it (`cells_for` shares one copy of a planner's
        spec, never changed, among its seeds) and the JSON ``texts`` of its scenario and
        planner: the fingerprint `_compute_fingerprint` gives, without copying and
        serialising them again for every seed (0.9 ms a cell for an Algorithm instance)."""
        cell = object.__new__(cls)
        for name, value in (
            ("scenario_name", scenario_name),
            ("scenario", scenario),
            ("planner_name", planner_name),
            ("planner", planner),
            ("seed", seed),
            ("steps", steps),
        ):
            object.__setattr__(cell, name, value)
        _check_key_length(cell)
        object.__setattr__(cell, "_fingerprint", _fingerprint(*texts, seed, steps))
        return cell

    @property
    def key(self) -> str:
        """File-name-safe identifier of the cell."""
        parts = [self.scenario_name, self.planner_name, f"seed{self.seed}"]
        if self.steps is not None:
            parts.append(f"steps{self.steps}")
        raw = KEY_SEPARATOR.join(map(str, parts))
        return re.sub(r"[^A-Za-z0-9_.-]", "-", raw)

    @property
    def fingerprint(self) -> str:
        """SHA-256 of what the run depends on: scenario values, planner spec (with the
        installed plugin an algorithm name resolves to, `_planner_doc`), seed, steps.

        The key holds only names; the fingerprint, stored in the saved run, tells a cached
        result computed for a different scenario or planner under the same names. Computed
        when the cell is built.
        """
        return self._fingerprint

    def _compute_fingerprint(self) -> str:
        doc = {
            "scenario": self.scenario.to_dict(degrees=False),
            "planner": _planner_doc(self.planner),
            "seed": self.seed,
            "steps": self.steps,
        }
        try:
            text = _json_text(doc)
        except ValueError as exc:
            raise ValueError(f"planner {self.planner_name!r}: {exc}") from None
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    def _identity(self) -> tuple[Any, ...]:
        return (self.scenario_name, self.planner_name, self.seed, self.steps, self._fingerprint)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Cell):
            return NotImplemented
        return self._identity() == other._identity()

    def __hash__(self) -> int:
        return hash(self._identity())


def _planner_doc(items: tuple[tuple[str, Any], ...]) -> dict[str, Any]:
    """The planner part of a cell's fingerprint: the spec's pairs, and for a ParetoPlanner
    spec whose algorithm is an installed plugin's name, the plugin as the run records it
    (`uavobs.algorithms.registry.plugin_source`: entry point, distribution, version), so
    that a result another plugin or version computed under that name is not this cell's.
    A spec of a built-in name has the fingerprint it had before plugins."""
    doc = dict(items)
    algorithm, kind = doc.get("algorithm"), doc.get("kind", "pareto")
    if not isinstance(algorithm, str):
        return doc
    from uavobs.algorithms.registry import plugin_source

    source = plugin_source(algorithm.lower())
    if source is None:  # a built-in name (or none): the spec alone, no kind resolved
        return doc
    from uavobs.planners import ParetoPlanner

    try:  # a ParetoPlanner (sub)class given as a class or as "module:Class" too
        pareto = issubclass(_planner_class(kind), ParetoPlanner)
    except (TypeError, ValueError, ImportError):  # not a planner kind: make_planner says so
        pareto = False
    if pareto:
        doc["algorithm_plugin"] = source
    return doc


def _json_text(value: Any) -> str:
    """``value`` as the fingerprint's JSON writes it (`_json_ready`); a ValueError saying why
    when it cannot be written (a list that holds itself)."""
    try:
        return json.dumps(_json_ready(value), sort_keys=True, default=_stable_json)
    except (ValueError, RecursionError) as exc:
        raise ValueError(
            f"its spec cannot be written as the cache fingerprint's JSON ({exc})"
        ) from None


_JSON_KEYS = str | int | float | bool | None
"""The dict keys json writes (as strings)."""


def _json_ready(value: Any) -> Any:
    """``value`` with every dict (in lists, tuples and dicts, not in objects, which `plain`
    describes) whose keys json cannot write or sort (a tuple key; str and int keys in one
    dict) as ``{"<dict>": [[key, value], ...]}``, the keys as `plain` gives them, in the
    order of their JSON text: json.dumps stopped on such a spec with a TypeError naming
    no planner. Every other value is written as before."""
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    if not isinstance(value, dict):
        return value
    items = [(k, _json_ready(v)) for k, v in value.items()]
    if all(isinstance(k, _JSON_KEYS) for k, _ in items):
        try:
            sorted(k for k, _ in items)
        except TypeError:
            pass
        else:
            return dict(items)
    pairs = [[_stable_json(k), v] for k, v in items]
    pairs.sort(key=lambda kv: json.dumps(kv[0], sort_keys=True, default=_stable_json))
    return {"<dict>": pairs}


def _fingerprint(scenario_text: str, planner_text: str, seed: int, steps: int | None) -> str:
    """`Cell._compute_fingerprint` from the JSON texts of the scenario and the planner: the
    same text as the whole document's dump (keys in sorted order, json's separators)."""
    text = (
        f'{{"planner": {planner_text}, "scenario": {scenario_text}, '
        f'"seed": {json.dumps(seed)}, "steps": {json.dumps(steps)}}}'
    )
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _spec_items(planner: Any) -> tuple[tuple[str, Any], ...]:
    """A spec's (key, value) pairs, sorted; a mapping is taken too."""
    if isinstance(planner, Mapping):
        return tuple(sorted(dict(planner).items()))
    return tuple(planner)


def _spec_copy(planner: Any, planner_name: str = "") -> tuple[tuple[str, Any], ...]:
    """A deep copy of a spec's pairs. A pymoo callback in it that cannot be copied (one
    holding a lock, say) is shared instead, as `ParetoPlanner` shares an Algorithm's
    callback between its steps (such a spec then runs in this process only: a worker
    process needs it pickled); anything else that cannot be copied could not run either,
    and is refused (ValueError)."""
    items = _spec_items(planner)
    try:
        return copy.deepcopy(items)
    except Exception:
        pass
    memo = {id(cb): cb for _, v in items if (cb := getattr(v, "callback", None)) is not None}
    try:
        return copy.deepcopy(items, memo)
    except Exception as exc:
        raise ValueError(
            f"planner {planner_name!r}: the spec cannot be copied, so it cannot run "
            f"({type(exc).__name__}: {exc})"
        ) from None


def _check_key_length(cell: Cell) -> None:
    n = len(cell.key.encode("utf-8"))
    if n > MAX_KEY_BYTES:
        raise ValueError(
            f"scenario {cell.scenario_name!r} with planner {cell.planner_name!r}: the cell key "
            f"(its result file stem) is {n} bytes, at most {MAX_KEY_BYTES} (a file name holds "
            "255, and the temporary file a result is written through adds 19); use shorter "
            "names"
        )


def _stable_json(obj: Any) -> Any:
    """JSON stand-in for a spec value that is not JSON (`uavobs._plain.plain`): numpy values by
    value (as a saved run writes them), an object (an Algorithm instance, a decision rule) by
    its class and its public settings, never by a repr that may hold a memory address: two
    instances with other settings under one planner name never share a cached run."""
    from uavobs._plain import plain

    return plain(obj)


def cells_for(
    scenarios: Mapping[str, Scenario],
    planners: Mapping[str, Mapping[str, Any]],
    seeds: Iterable[int],
    steps: int | None = None,
) -> list[Cell]:
    """The full product scenarios x planners x seeds as a list of cells.

    Everything is checked here, so a bad input fails before any run, not in a worker: each
    scenario is a `Scenario`, each seed an integer >= 0, ``steps`` an integer in
    [1, 1000000] or None (the scenario's own step count), each planner spec builds
    (`make_planner` and the `RUN_OPTIONS` values), no name holds the key separator "__",
    and no two cells share a `Cell.key` (their result file), which names that differ only
    in characters a file name cannot hold ("a/b" and "a-b") would."""
    from uavobs.simulation import check_run_options

    if not isinstance(scenarios, Mapping):
        raise TypeError(
            "scenarios: must be a mapping of names to Scenarios, e.g. "
            f"{{'paper': Scenario.paper()}}, got {type(scenarios).__name__}"
        )
    if not isinstance(planners, Mapping):
        raise TypeError(
            "planners: must be a mapping of names to planner specs (dicts), got "
            f"{type(planners).__name__}"
        )
    for what, names in (("scenario", scenarios), ("planner", planners)):
        for name in names:
            if KEY_SEPARATOR in str(name):
                raise ValueError(
                    f"{what} name {name!r}: must not contain {KEY_SEPARATOR!r}, which separates "
                    "the scenario, planner, seed and steps in a cell's key and result file name"
                )
    for name, sc in scenarios.items():
        if not isinstance(sc, Scenario):
            raise ValueError(
                f"scenario {name!r}: must be a uavobs Scenario, got {type(sc).__name__}"
            )
    for name, spec in planners.items():
        try:
            make_planner(spec)
            check_run_options(**_split_spec(spec)[1])
        except (TypeError, ValueError) as exc:
            raise ValueError(f"planner {name!r}: {exc}") from None
    if isinstance(seeds, str | bytes) or not isinstance(seeds, Iterable):
        raise ValueError(f"seeds: must be an iterable of integers >= 0, got {seeds!r}")
    seeds = [_int_in("seeds", s, 0, math.inf, "integers >= 0") for s in seeds]
    if steps is not None:
        steps = _int_in("steps", steps, 1, MAX_STEPS, f"an integer in [1, {MAX_STEPS}] or None")
    # one copy and one JSON text per planner spec and per scenario, shared by their cells
    specs = {pn: _spec_copy(spec, pn) for pn, spec in planners.items()}
    spec_texts = {}
    for pn, items in specs.items():
        try:
            spec_texts[pn] = _json_text(_planner_doc(items))
        except ValueError as exc:
            raise ValueError(f"planner {pn!r}: {exc}") from None
    cells = [
        Cell._built(sn, sc, pn, spec, seed, steps, (sc_text, spec_texts[pn]))
        for sn, sc in scenarios.items()
        for sc_text in (_json_text(sc.to_dict(degrees=False)),)
        for pn, spec in specs.items()
        for seed in seeds
    ]
    first: dict[str, Cell] = {}
    for c in cells:
        # keys are ASCII: lower() is their case folding. Two keys differing only in case
        # name one file on a case-insensitive file system (macOS and Windows by default)
        other = first.setdefault(c.key.lower(), c)
        if other is c:
            continue
        if (other.scenario_name, other.planner_name) == (c.scenario_name, c.planner_name):
            raise ValueError(f"seeds: {c.seed} is given more than once")
        field = {
            (True, False): "scenarios",
            (False, True): "planners",
        }.get((other.scenario_name != c.scenario_name, other.planner_name != c.planner_name))
        raise ValueError(
            f"{field or 'scenarios/planners'}: scenario {other.scenario_name!r} with planner "
            f"{other.planner_name!r} and scenario {c.scenario_name!r} with planner "
            f"{c.planner_name!r} share the cell key and result file stem {c.key!r} (a key "
            "keeps A-Z a-z 0-9 _ . - and turns other characters into '-'"
            + (
                f"; {other.key!r} differs only in case, the same file on a case-insensitive "
                "file system"
                if other.key != c.key
                else ""
            )
            + "); rename one"
        )
    return cells


def cell_path(out_dir: str | os.PathLike, cell: Cell) -> str:
    """Base path (without suffix) of the cell's result files."""
    return os.path.join(os.fspath(out_dir), cell.key)


def _done(out_dir: str, cell: Cell) -> bool:
    """True when the cell's result is saved, complete and known to be this cell's
    (`_saved_run`)."""
    return _saved_run(out_dir, cell) is not None


def _saved_run(out_dir: str, cell: Cell) -> Run | None:
    """The cell's saved run when it is saved, complete and known to be this cell's; else None.

    None (the cell is recomputed and the files replaced) when either file is missing or
    unreadable, when the .json records no digest of its .npz (a save from before digests)
    or no cell fingerprint (a plain `Run.save`, or a save from before fingerprints): what
    such a result was computed for cannot be told; and when it is this cell's but does not
    load (`Run.load`: an array missing or of another shape), or records another scenario,
    seed or step count than the cell's (an edited .json keeps its fingerprint). ValueError
    when it is another cell's (another scenario, planner, seed or step count under the same
    names).
    """
    from uavobs.simulation import _read_run_files, _run_from

    base = cell_path(out_dir, cell)
    try:
        doc, data = _read_run_files(base)
    except (OSError, ValueError):
        return None
    if "npz_sha256" not in doc:
        return None
    meta = doc.get("meta")
    saved = meta.get("cell_fingerprint") if isinstance(meta, dict) else None
    if saved is None:
        return None
    if saved != cell.fingerprint:
        raise ValueError(
            f"{base}.json: computed for another scenario, planner, seed or step count under "
            f"the same names as cell {cell.key}; use another output folder or remove the file"
        )
    try:  # this cell's: done only if it loads (what load_results does with it)
        run = _run_from(base, doc, data)
    except ValueError:
        return None
    # the fingerprint is a claim the .json makes of itself, not a digest of it: a .json whose
    # scenario or seed was edited (or an .npz of another step count under its digest) kept
    # it, and was returned as this cell's run. What the run records must be the cell's
    if (
        run.seed != cell.seed
        or run.scenario != cell.scenario
        or run.n_steps != (cell.steps if cell.steps is not None else cell.scenario.n_steps)
    ):
        return None
    return run


def compute_cell(cell: Cell) -> Run:
    """Run one cell and return its `uavobs.simulation.Run` (with the cell's names and
    fingerprint in ``meta``) without writing anything; what a dask worker runs."""
    from uavobs.simulation import simulate

    # a copy: a run may change objects in the spec (a callback's data), never the cell's
    spec, options = _split_spec(dict(_spec_copy(cell.planner, cell.planner_name)))
    run = simulate(cell.scenario, make_planner(spec), seed=cell.seed, steps=cell.steps, **options)
    run.meta.update(
        {
            "scenario_name": cell.scenario_name,
            "planner_name": cell.planner_name,
            "cell_fingerprint": cell.fingerprint,
        }
    )
    return run


def run_cell(cell: Cell, out_dir: str) -> str:
    """Run one cell and save it (atomically); returns the base path. Runs in any local worker."""
    compute_cell(cell).save(cell_path(out_dir, cell))
    return cell_path(out_dir, cell)


def _in_cell(cell: Cell, exc: Exception, crossing: bool) -> Exception:
    """``exc`` with the cell named in a note (kept through pickling, shown by the CLI). When
    it must cross to another process (``crossing``) and would not survive the trip, a
    RuntimeError of the same message naming its type and the cell instead."""
    import pickle

    exc.add_note(f"in cell {cell.key}")
    if not crossing:
        return exc
    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:
        plain = RuntimeError(f"{type(exc).__name__}: {exc}")
        plain.add_note(f"in cell {cell.key}")
        return plain
    return exc


def _compute_named(cell: Cell) -> Run:
    """`compute_cell` whose error names the cell (what a dask worker runs)."""
    try:
        return compute_cell(cell)
    except Exception as exc:
        named = _in_cell(cell, exc, crossing=True)
        if named is exc:
            raise  # as it was raised: its cause and traceback kept
        raise named from None


def _run_named(cell: Cell, out_dir: str, crossing: bool = True) -> str:
    """`run_cell` whose error names the cell (what a local worker runs; ``crossing=False``
    in this process)."""
    try:
        return run_cell(cell, out_dir)
    except Exception as exc:
        named = _in_cell(cell, exc, crossing)
        if named is exc:
            raise  # as it was raised: its cause and traceback kept
        raise named from None


_WATCHED_PARENT: int | None = None


def _watch_parent(parent: int) -> None:
    """In a local worker: end this process (at once, without cleanups) once the sweep's
    process ``parent`` is gone. A sweep killed by a signal it cannot catch (SIGKILL, or
    SIGTERM in a library caller) left loky's workers computing the cells they held, writing
    into the folder it no longer locked, then idling for minutes; the temporary file of a
    save cut short is removed by the next sweep into the folder. Nothing is watched in the
    sweep's own process, nor where the worker's parent is not the sweep; a worker that has
    not run a cell yet is not watched (it holds none, and ends at loky's idle timeout)."""
    global _WATCHED_PARENT
    if os.getpid() == parent:
        return  # joblib runs the cells in the sweep's own process (threads, no loky)
    if _WATCHED_PARENT == parent:
        return
    if os.getppid() != parent:
        try:
            os.kill(parent, 0)
        except ProcessLookupError:  # orphaned before this cell: it is not started
            os._exit(1)
        except OSError:
            pass
        return  # another process layout, the sweep still there: no watch
    _WATCHED_PARENT = parent

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL)
        os._exit(1)

    threading.Thread(target=watch, name="uavobs-parent-watch", daemon=True).start()


PARENT_POLL = 0.5
"""How often [s] a local worker checks that its sweep's process is still there."""


def _run_caught(
    cell: Cell,
    out_dir: str,
    crossing: bool = True,
    catch: bool = True,
    parent: int | None = None,
) -> tuple[Cell, str | Exception]:
    """The cell and `_run_named`'s path, or (``catch``) its error instead of raising it, so
    that the sweep, not the worker, decides whether the other cells go on; ``parent``: the
    sweep's process id, when this runs in a local worker (`_watch_parent`)."""
    if parent is not None:
        _watch_parent(parent)
    try:
        return cell, _run_named(cell, out_dir, crossing)
    except Exception as exc:
        if not catch:
            raise
        return cell, exc


def _drop_frames(exc: BaseException | None, outer: BaseException | None) -> None:
    """Clear the local variables of the finished frames in ``exc``'s traceback (and in the
    errors chained to it in the cell), keeping the traceback's lines: an error kept until
    the sweep ends (``errors="continue"``) held its whole run (the simulate frame's arrays,
    the planner, the filter), 6 MiB for a 10,000-step cell. The walk stops at ``outer``,
    the error the sweep's caller was handling when it started the sweep (every error
    raised in a cell has it in its chain): that one is the caller's."""
    import traceback

    seen: set[int] = set()
    while exc is not None and exc is not outer and id(exc) not in seen:
        seen.add(id(exc))
        traceback.clear_frames(exc.__traceback__)
        exc = exc.__cause__ or exc.__context__


DASK_MISSING = 'scheduler: a dask cluster needs dask.distributed: pip install "uavobs[dask]"'
"""The ImportError of a ``scheduler`` sweep without dask installed (the CLI says it in one line)."""


def _uuid() -> str:
    return uuid.uuid4().hex[:8]


def _dask_client():
    """dask.distributed's (Client, as_completed), or an ImportError saying how to install it."""
    try:
        from dask.distributed import Client, as_completed
    except ImportError as exc:
        raise ImportError(DASK_MISSING) from exc
    return Client, as_completed


ERRORS = ("raise", "continue")
"""The values of `run_sweep`'s ``errors``."""

WORKER_TIMEOUT = 60.0
"""`run_sweep`'s default wait [s] for a dask scheduler's first worker."""


def run_sweep(
    cells: list[Cell],
    out_dir: str | os.PathLike,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    errors: str = "raise",
    worker_timeout: float = WORKER_TIMEOUT,
) -> list[str]:
    """Run every cell whose result is missing; returns the base paths of all cells.

    ``jobs`` local worker processes (joblib/loky; 1 = in this process; an integer in
    [1, 256]), or a dask.distributed scheduler address (``tcp://host:port`` or ``host:port``,
    port in [1, 65535]) given as ``scheduler``. ``out_dir`` is created if missing. Local
    workers save their own cells; a dask worker sends its run back and this process saves
    it, so the cluster's workers need not share this machine's file system (each needs
    uavobs installed, and a planner class given as "module:Class" importable).

    A saved cell is reused only when it is known to be this cell's (`load_results` checks
    the same); the sweep holds a lock on ``out_dir`` (`LOCK_NAME`), so a second sweep into
    the same folder is refused while one runs (BlockingIOError); temporary files that a
    killed save of a cell left are removed before it is recomputed, and by a local sweep
    that an error stops (its workers are killed, a save among them); ``jobs`` is not used
    with a ``scheduler``.

    An error in a cell carries the cell's key in a note (``exc.__notes__``). With
    ``errors="raise"`` (default) the first one is raised once the cells finished before it
    are saved, and the cells not yet started are not run. With ``errors="continue"`` every
    other cell is run and saved, then the errors are raised together as one
    ``ExceptionGroup`` ("k of n cells failed ..."), in the order of ``cells`` (their
    tracebacks keep their lines, not their frames' variables); a sweep started again
    recomputes only the failed cells. ``progress(done, total)`` counts a failed cell as
    done. A local worker process that dies (a crash, an out-of-memory kill) breaks loky's
    pool: with ``errors="raise"`` that ends the sweep (loky's TerminatedWorkerError, a
    `concurrent.futures.BrokenExecutor`); with ``"continue"`` the cells not yet done run
    again (those the pool held one at a time, so that a death is the error of the cell
    that caused it; the others in a new pool).

    A ``scheduler`` that has no worker within ``worker_timeout`` seconds (a positive number,
    or inf to wait for ever) is a TimeoutError (an OSError) before any cell is sent.
    """
    jobs = _int_in("jobs", jobs, 1, MAX_JOBS, f"an integer in [1, {MAX_JOBS}]")
    cells = _cell_list(cells)
    unique = _unique_cells(cells)
    if errors not in ERRORS:
        raise ValueError(f"errors: must be one of {', '.join(map(repr, ERRORS))}, got {errors!r}")
    worker_timeout = check_real(
        "worker_timeout", worker_timeout, 0.0, low_open=True, allow_inf=True
    )
    if scheduler is not None:
        m = _SCHEDULER.fullmatch(scheduler) if isinstance(scheduler, str) else None
        if m is None or not 1 <= int(m.group(2)) <= 65535:
            raise ValueError(
                "scheduler: must be an address host:port or tcp://host:port with a port in "
                f"[1, 65535], or None for local processes, got {scheduler!r}"
            )
        dask = _dask_client()  # before any work: dask may not be installed
    else:
        dask = None
    out_dir = os.fspath(out_dir)
    if os.path.lexists(out_dir) and not os.path.isdir(out_dir):
        # a link to nothing too: os.makedirs failed on it with "[Errno 17] File exists"
        what = "a link to nothing" if not os.path.exists(out_dir) else "a file"
        raise ValueError(f"out_dir: must be a directory, {out_dir} is {what}")
    os.makedirs(out_dir, exist_ok=True)
    with _sweep_lock(out_dir):
        failed = _run_sweep_locked(
            unique, out_dir, jobs, scheduler, dask, progress, errors, worker_timeout
        )
    if failed:
        order = {c.key: i for i, c in enumerate(unique)}
        failed.sort(key=lambda kv: order[kv[0]])
        k, n = len(failed), len(unique)
        raise ExceptionGroup(
            f"{k} of {n} cells failed (the others are saved)"
            if k < n
            else (f"all {n} cells failed" if n > 1 else "the cell failed"),
            [exc for _, exc in failed],
        )
    return [cell_path(out_dir, c) for c in cells]


def _cell_list(cells: Any) -> list[Cell]:
    """``cells`` as a list; a TypeError naming what is not a `Cell` (a lone cell, a spec
    dict, a key string), which otherwise failed as "'Cell' object is not iterable" or
    "'str' object has no attribute 'key'"."""
    if (
        isinstance(cells, Cell)
        or isinstance(cells, str | bytes | Mapping)
        or not isinstance(cells, Iterable)
    ):
        raise TypeError(
            "cells: must be a list of Cells (from cells_for), got "
            f"{type(cells).__name__}" + (": give [cell]" if isinstance(cells, Cell) else "")
        )
    cells = list(cells)
    for i, c in enumerate(cells):
        if not isinstance(c, Cell):
            raise TypeError(
                f"cells: must be a list of Cells (from cells_for), got {type(c).__name__} "
                f"{c!r} at index {i}"
            )
    return cells


def _unique_cells(cells: list[Cell]) -> list[Cell]:
    """``cells`` with each cell once (a repeated cell, e.g. from two `cells_for` lists
    joined, is run once); a ValueError, before any work, when two different cells share a
    `Cell.key`: their results would be written to one file, the second over the first."""
    seen: dict[str, Cell] = {}
    unique = []
    for c in cells:
        # case-folded, as cells_for checks: keys differing only in case name one file on a
        # case-insensitive file system (macOS and Windows by default)
        other = seen.get(c.key.lower())
        if other is None:
            seen[c.key.lower()] = c
            unique.append(c)
        elif other != c:
            case = (
                f"; {other.key!r} and {c.key!r} differ only in case, one file on a "
                "case-insensitive file system"
                if other.key != c.key
                else ", with other scenario values, planner specs or step counts"
            )
            raise ValueError(
                f"cells: two different cells share the key and result file stem {c.key!r} "
                f"(scenario {other.scenario_name!r} with planner {other.planner_name!r} and "
                f"scenario {c.scenario_name!r} with planner {c.planner_name!r}{case}); "
                "rename one"
            )
    return unique


LOCK_NAME = ".uavobs-sweep.lock"
"""The file in a sweep's ``out_dir`` that `run_sweep` holds an exclusive lock on."""


@contextlib.contextmanager
def _sweep_lock(out_dir: str) -> Iterator[None]:
    """Hold an exclusive advisory lock on ``out_dir`` for one sweep: a second sweep into the
    same folder is refused (BlockingIOError, an OSError) instead of computing the same cells
    twice, or another spec's cells under the same names, while the first one writes them.
    Without ``fcntl`` (Windows), or on a file system that has no locks, nothing is locked."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover
        yield
        return
    import stat

    path = os.path.join(out_dir, LOCK_NAME)
    try:  # never through a link: a received folder's lock file may point anywhere
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK, 0o666)
    except OSError:
        if os.path.isdir(path) and not os.path.islink(path):
            raise ValueError(f"out_dir: cannot write {path}: a folder has that name") from None
        if os.path.islink(path):
            raise ValueError(
                f"out_dir: {path} is a symbolic link (to {os.readlink(path)!r}), not a "
                "sweep's lock file; remove it"
            ) from None
        raise
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise ValueError(
                f"out_dir: {path} is not a regular file, so not a sweep's lock; remove it"
            )
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise BlockingIOError(
                f"out_dir: another sweep is writing into {out_dir}; wait for it to end, or "
                "use another folder"
            ) from None
        except OSError:  # a file system without locks (some network mounts): unlocked
            locked = False
        else:
            locked = True
        try:
            yield
        finally:
            if locked:
                fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


def _remove_stale_temporaries(out_dir: str, cells: list[Cell]) -> None:
    """Remove the hidden temporary files that a killed save of these cells left (written by
    `uavobs._io` as ".<name>.<random>.tmp"; with the folder locked none is being written)."""
    from uavobs._io import temporary_target

    names = {f"{c.key}{ext}" for c in cells for ext in (".json", ".npz")}
    for entry in os.scandir(out_dir):
        # `uavobs._io`'s own rule; a link or another name under a cell's is someone else's
        if temporary_target(entry.name) in names and entry.is_file(follow_symlinks=False):
            with contextlib.suppress(OSError):
                os.unlink(entry.path)


def _check_sendable(cells: list[Cell]) -> None:
    """A ValueError naming the planner whose spec cannot be pickled (by cloudpickle, as loky
    and dask send cells), before any work: joblib's own error names no cell."""
    try:  # the cloudpickle joblib uses: its own copy up to joblib 1.5, the package after
        from joblib.externals import cloudpickle
    except ImportError:
        import cloudpickle

    seen: set[int] = set()
    for c in cells:
        if id(c.planner) in seen:
            continue
        seen.add(id(c.planner))
        try:
            cloudpickle.dumps(c.planner)
        except Exception as exc:
            raise ValueError(
                f"planner {c.planner_name!r}: its spec cannot be sent to worker processes "
                f"({type(exc).__name__}: {exc}); run it with jobs=1"
            ) from None


def _run_sweep_locked(
    cells: list[Cell],
    out_dir: str,
    jobs: int,
    scheduler: str | None,
    dask: tuple[Any, Any] | None,
    progress: Callable[[int, int], None] | None,
    errors: str,
    worker_timeout: float,
) -> list[tuple[str, Exception]]:
    """`run_sweep` with ``out_dir`` locked; ``dask`` is `_dask_client`'s pair when
    ``scheduler`` is given. Returns the failed cells' (key, error) with ``errors="continue"``
    (with ``"raise"`` the first error is raised)."""
    todo = [c for c in cells if not _done(out_dir, c)]
    # a folder in the way of a result, refused before any work (not after the cells before
    # it and the cell itself ran)
    check_not_folders(
        (cell_path(out_dir, c) + ext for c in todo for ext in (".json", ".npz")), "out_dir"
    )
    if todo and (scheduler is not None or jobs > 1):
        _check_sendable(todo)
    _remove_stale_temporaries(out_dir, todo)
    n_total, n_done = len(cells), len(cells) - len(todo)
    failed: list[tuple[str, Exception]] = []
    keep_going = errors == "continue"
    outer = sys.exc_info()[1]  # the caller's, if it sweeps while handling an error

    def finished(cell: Cell, error: Exception | None = None) -> None:
        nonlocal n_done
        if error is not None:
            if not keep_going:
                raise error
            _drop_frames(error, outer)
            failed.append((cell.key, error))
        n_done += 1
        if progress is not None:
            progress(n_done, n_total)

    if progress is not None:
        progress(n_done, n_total)
    if not todo:
        return failed
    if scheduler is not None:
        assert dask is not None  # run_sweep gives _dask_client's pair with a scheduler
        Client, as_completed = dask
        try:
            client = Client(scheduler)
        except (OSError, TimeoutError) as exc:
            # the machine, not the input: a ConnectionError (an OSError), exit 1 in the CLI
            raise ConnectionError(f"scheduler: cannot connect to {scheduler!r} ({exc})") from None
        with client:
            try:
                client.wait_for_workers(
                    1, timeout=None if math.isinf(worker_timeout) else worker_timeout
                )
            except TimeoutError:
                raise TimeoutError(
                    f"scheduler: no worker joined {scheduler!r} within {worker_timeout:g} s "
                    "(start workers with: dask worker <address>; or give a longer "
                    "worker_timeout, on the command line --worker-timeout)"
                ) from None
            futures = client.map(
                _compute_named,
                todo,
                pure=False,
                key=[f"uavobs-{c.key}-{_uuid()}" for c in todo],
            )
            cell_of = dict(zip(futures, todo, strict=True))
            for fut in as_completed(futures):
                cell = cell_of[fut]
                try:
                    run = fut.result()
                except Exception as exc:
                    # an error raised by dask itself, not in the cell's code (KilledWorker:
                    # the workers that ran it died, a crash or an out-of-memory kill) carries
                    # no cell note yet: name the cell as a local sweep does
                    if f"in cell {cell.key}" not in getattr(exc, "__notes__", ()):
                        exc = _in_cell(cell, exc, crossing=False)
                    finished(cell, exc)
                else:
                    # saved here, by the client: the workers need not see out_dir
                    try:
                        run.save(cell_path(out_dir, cell))
                    except Exception as exc:  # e.g. a full disk: this cell's error
                        finished(cell, _in_cell(cell, exc, crossing=False))
                    else:
                        finished(cell)
                fut.release()
    elif jobs == 1:
        for c in todo:
            _, result = _run_caught(c, out_dir, crossing=False)
            finished(c, result if isinstance(result, Exception) else None)
    else:
        from concurrent.futures import BrokenExecutor

        from joblib import Parallel, delayed

        me = os.getpid()
        reported: set[str] = set()

        def run_local(batch: list[Cell], n_jobs: int, sent: list[Cell] | None = None) -> None:
            par = Parallel(n_jobs=n_jobs, return_as="generator_unordered", backend="loky")

            # unordered: each result comes with its cell. With errors="raise" the worker
            # raises, and joblib cancels the cells not yet started (a generator closed by an
            # error raised here instead would warn about the cancelled cells)
            def tasks() -> Iterator[Any]:
                for c in batch:  # joblib takes them in order, a few ahead of the workers
                    if sent is not None:
                        sent.append(c)
                    yield delayed(_run_caught)(c, out_dir, catch=keep_going, parent=me)

            results = par(tasks())
            try:
                for c, result in results:
                    reported.add(c.key)
                    finished(c, result if isinstance(result, Exception) else None)
            except BaseException:
                # an error raised here (a progress callback's, a Ctrl-C between two results)
                # leaves the generator open: closed now, joblib stops the workers before the
                # sweep removes their temporaries (an error from a worker has closed it)
                results.close()
                raise

        pending, broke = todo, False
        try:
            while pending:
                sent: list[Cell] = []
                try:
                    run_local(pending, jobs, sent)
                    break
                except BrokenExecutor:  # loky's TerminatedWorkerError: a worker process died
                    taken = list(sent)
                    if not keep_going or not taken:  # not taken: the pool broke by itself
                        raise
                    broke = True
                # a crash or an out-of-memory kill took the pool and the cells it had been
                # sent: those not yet reported run one at a time, each alone in a worker, so
                # that a death is the error of the cell that caused it; the cells never sent
                # go on in a new pool of ``jobs`` workers
                for c in taken:
                    if c.key in reported:
                        continue
                    if _done(out_dir, c):  # saved before the pool went down
                        reported.add(c.key)
                        finished(c)
                        continue
                    try:
                        run_local([c], 2)  # 2: a worker process (one job runs in this one)
                    except BrokenExecutor as exc:
                        reported.add(c.key)
                        finished(c, _in_cell(c, exc, crossing=False))
                pending = pending[len(taken) :]
        except BaseException:
            # a sweep stopped by an error (a cell's under errors="raise", a dying worker,
            # Ctrl-C): joblib has killed the pool's workers (loky's abort) before the error
            # got here, so a neighbour cut short in its save left hidden temporaries, which
            # only a sweep started again into this folder would remove; none is being
            # written now. Suppressed: an OSError here must not hide the sweep's error
            with contextlib.suppress(OSError):
                _remove_stale_temporaries(out_dir, todo)
            raise
        if broke:
            # loky SIGKILLs the pool's other workers too: a save cut short left its hidden
            # temporaries, of a cell that is done now, which no later sweep removes (it
            # removes those of the cells it recomputes); none of ours is being written now
            _remove_stale_temporaries(out_dir, todo)
    return failed


def load_results(cells: list[Cell], out_dir: str | os.PathLike) -> dict[str, Any]:
    """Load the saved run of every cell, keyed by ``cell.key``.

    Each must be this cell's (`run_sweep`'s check): a missing or incomplete result is a
    FileNotFoundError, one computed for another cell or with no cell fingerprint a
    ValueError, rather than another spec's run returned under this cell's name.
    """
    from uavobs.simulation import Run

    out_dir = os.fspath(out_dir)
    runs = {}
    for c in _cell_list(cells):
        base = cell_path(out_dir, c)
        run = _saved_run(out_dir, c)  # raises for another cell's
        if run is None:
            try:
                Run.load(base)
            except FileNotFoundError:
                why = ""
            except (OSError, ValueError) as exc:  # say why: unreadable, damaged, mixed
                why = f" ({exc})"
            else:
                raise ValueError(
                    f"{base}.json: not known to be cell {c.key}'s (no cell fingerprint, no "
                    "digest of its .npz, or another scenario, seed or step count than the "
                    "fingerprint's); run_sweep(cells, out_dir) recomputes it"
                )
            raise FileNotFoundError(
                f"{base}: no complete result of cell {c.key}{why}; run run_sweep(cells, "
                "out_dir) first"
            )
        runs[c.key] = run
    return runs
