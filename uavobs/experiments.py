"""Sweeps: scenarios x planners x seeds, in local worker processes or on a dask cluster.

Each cell is one closed-loop run, saved as its own result file (``Run.save``, atomic), so a
sweep killed part-way and started again recomputes only the missing cells. A cell's result
depends only on its scenario, planner spec and seed: the same seed gives identical results
whichever backend and worker ran it.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from uavobs.scenario import Scenario

__all__ = [
    "Cell",
    "make_planner",
    "cells_for",
    "run_cell",
    "run_sweep",
    "cell_path",
    "load_results",
]


RUN_OPTIONS = ("filter", "initial_estimate")
"""Spec keys that go to ``simulate`` instead of the planner (estimator and filter start)."""


def _split_spec(spec: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(planner keys, ``simulate`` options) of a planner spec."""
    spec = dict(spec)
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


def make_planner(spec: Mapping[str, Any]):
    """Build a planner from a plain, picklable spec dict.

    ``{"kind": "pareto", "algorithm": "ncmowoa", "objective": "mmd", ...}``,
    ``{"kind": "grid", "objective": "mmd", "n": 101}`` or
    ``{"kind": "gradient", "objective": "separation", ...}``; or your own planner (any class
    with ``plan(state) -> Plan`` and ``describe() -> dict``) as ``{"kind": MyPlanner, ...}``
    or, importable in every worker, ``{"kind": "mypackage.planners:MyPlanner", ...}``. The
    other keys go to the planner's constructor, except `RUN_OPTIONS` ("filter": "ukf",
    "initial_estimate": "random"), which `run_cell` passes to ``simulate``. A key no
    constructor takes is a ValueError naming it (a constructor with ``**kwargs`` takes any).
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


@dataclass(frozen=True)
class Cell:
    """One run of a sweep: a named scenario, a named planner spec and a seed."""

    scenario_name: str
    scenario: Scenario
    planner_name: str
    planner: tuple[tuple[str, Any], ...]
    seed: int
    steps: int | None = None

    @property
    def key(self) -> str:
        """File-name-safe identifier of the cell."""
        raw = f"{self.scenario_name}__{self.planner_name}__seed{self.seed}"
        if self.steps is not None:
            raw += f"__steps{self.steps}"
        return re.sub(r"[^A-Za-z0-9_.-]", "-", raw)

    @property
    def fingerprint(self) -> str:
        """SHA-256 of what the run depends on: scenario values, planner spec, seed, steps.

        The key holds only names; the fingerprint, stored in the saved run, tells a cached
        result computed for a different scenario or planner under the same names.
        """
        doc = {
            "scenario": self.scenario.to_dict(degrees=False),
            "planner": dict(self.planner),
            "seed": self.seed,
            "steps": self.steps,
        }
        text = json.dumps(doc, sort_keys=True, default=_stable_json)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()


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

    Each planner spec is checked here (`make_planner` and the `RUN_OPTIONS` values), so a
    misspelt key fails before any run, not in a worker."""
    from uavobs.simulation import check_run_options

    for name, spec in planners.items():
        try:
            make_planner(spec)
            check_run_options(**_split_spec(spec)[1])
        except (TypeError, ValueError) as exc:
            raise ValueError(f"planner {name!r}: {exc}") from None
    seeds = [int(s) for s in seeds]
    return [
        Cell(sn, sc, pn, tuple(sorted(dict(spec).items())), seed, steps)
        for sn, sc in scenarios.items()
        for pn, spec in planners.items()
        for seed in seeds
    ]


def cell_path(out_dir: str | os.PathLike, cell: Cell) -> str:
    """Base path (without suffix) of the cell's result files."""
    return os.path.join(os.fspath(out_dir), cell.key)


def _done(out_dir: str, cell: Cell) -> bool:
    """True when the cell's result is saved and complete; ValueError if it is another cell's."""
    from uavobs.simulation import Run

    base = cell_path(out_dir, cell)
    doc = Run.saved_metadata(base)
    if doc is None:
        return False
    saved = doc.get("meta", {}).get("cell_fingerprint")
    if saved is not None and saved != cell.fingerprint:
        raise ValueError(
            f"{base}.json: computed for another scenario, planner or step count under the "
            f"same names as cell {cell.key}; use another output folder or remove the file"
        )
    return True


def run_cell(cell: Cell, out_dir: str) -> str:
    """Run one cell and save it (atomically); returns the base path. Runs in any worker."""
    from uavobs.simulation import simulate

    spec, options = _split_spec(dict(cell.planner))
    run = simulate(cell.scenario, make_planner(spec), seed=cell.seed, steps=cell.steps, **options)
    run.meta.update(
        {
            "scenario_name": cell.scenario_name,
            "planner_name": cell.planner_name,
            "cell_fingerprint": cell.fingerprint,
        }
    )
    run.save(cell_path(out_dir, cell))
    return cell_path(out_dir, cell)


def run_sweep(
    cells: list[Cell],
    out_dir: str | os.PathLike,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[str]:
    """Run every cell whose result is missing; returns the base paths of all cells.

    ``jobs`` local worker processes (joblib/loky; 1 = in this process), or a dask.distributed
    scheduler address (``tcp://host:port``) given as ``scheduler``.
    """
    out_dir = os.fspath(out_dir)
    os.makedirs(out_dir, exist_ok=True)
    todo = [c for c in cells if not _done(out_dir, c)]
    n_total, n_done = len(cells), len(cells) - len(todo)
    if progress is not None:
        progress(n_done, n_total)
    if todo:
        if scheduler is not None:
            from dask.distributed import Client, as_completed

            try:
                client = Client(scheduler)
            except (OSError, TimeoutError) as exc:
                raise ValueError(f"scheduler: cannot connect to {scheduler!r} ({exc})") from None
            with client:
                futures = client.map(run_cell, todo, out_dir=out_dir, pure=False)
                for fut in as_completed(futures):
                    fut.result()
                    n_done += 1
                    if progress is not None:
                        progress(n_done, n_total)
        elif jobs == 1:
            for c in todo:
                run_cell(c, out_dir)
                n_done += 1
                if progress is not None:
                    progress(n_done, n_total)
        else:
            from joblib import Parallel, delayed

            par = Parallel(n_jobs=jobs, return_as="generator_unordered", backend="loky")
            for _ in par(delayed(run_cell)(c, out_dir) for c in todo):
                n_done += 1
                if progress is not None:
                    progress(n_done, n_total)
    return [cell_path(out_dir, c) for c in cells]


def load_results(cells: list[Cell], out_dir: str | os.PathLike) -> dict[str, Any]:
    """Load the saved run of every cell, keyed by ``cell.key``."""
    from uavobs.simulation import Run

    return {c.key: Run.load(cell_path(out_dir, c)) for c in cells}
