"""Performance metrics: ITAE, the paper's GD/IGD, pymoo's GD/IGD/HV, reference fronts (SPEC 9).

The paper (section 5.4) uses the *sqrt-sum* forms

    GD  = sqrt(sum_i d_i**2) / |P|,     d_i  = min_j ||P_i - P*_j||
    IGD = sqrt(sum_j dh_j**2) / |P*|,   dh_j = min_i ||P*_j - P_i||

on objectives min-max normalised by the reference front's ideal and nadir. pymoo's
``GD``/``IGD`` are the *mean* distances ``mean_i d_i`` and ``mean_j dh_j``. They are related
by ``GD_paper * |P| / sqrt(|P|) = sqrt(mean_i d_i**2) >= mean_i d_i = GD_pymoo`` (RMS against
mean; equality iff all distances are equal), and likewise for IGD. Both are reported, named
apart (``*_paper`` and ``*_pymoo``). The paper's values depend on the reference front's
size, so ``pymoo_indicators`` records it (``n_ref``) with every number.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pymoo.core.problem import Problem
from pymoo.indicators.gd import GD
from pymoo.indicators.hv import HV
from pymoo.indicators.igd import IGD
from pymoo.indicators.igd_plus import IGDPlus
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting
from scipy.spatial.distance import cdist

from uavobs._checks import check_array, check_bool, check_int
from uavobs._itae import itae  # noqa: F401  (public here; lives below simulation)
from uavobs.algorithms._survival import NonDominatedFronts
from uavobs.algorithms.ncmowoa import constraint_violation
from uavobs.decision import _as_front


def _as_points(A: ArrayLike, name: str, n_obj: int | None = None) -> np.ndarray:
    """Validate a point set: finite, real, non-empty, shape (n, n_obj) (a 1-D input is one
    point), as ``TopsisCritic`` validates a front: a complex number or a string is a
    ValueError (``np.asarray(A, dtype=float)`` dropped the imaginary part with a warning and
    parsed strings as numbers)."""
    X = _as_front(A, name)
    if n_obj is not None and X.shape[1] != n_obj:
        raise ValueError(f"{name} must have {n_obj} objective columns, got {X.shape[1]}")
    return X


def _reference_bounds(
    ref: np.ndarray, scale: ArrayLike | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Ideal point and range of a reference front; a zero range becomes ``scale`` (or 1)."""
    ideal = ref.min(axis=0)
    span = ref.max(axis=0) - ideal
    what = f"a positive finite vector of length {len(span)}"
    if scale is None:
        fallback = np.ones_like(span)
    else:
        # numbers only: strings were parsed as numbers, complex numbers a bare numpy TypeError
        fallback = check_array("scale", scale, span.shape, what)
        if not np.all(fallback > 0):
            raise ValueError(f"scale: must be {what}, got {scale!r}")
    return ideal, np.where(span > 0.0, span, fallback)


def normalize_by_reference(
    F: ArrayLike, ref: ArrayLike, scale: ArrayLike | None = None
) -> np.ndarray:
    """``(F - ideal) / (nadir - ideal)`` with ideal/nadir of the reference front ``ref``.

    Columns where the reference front has zero range (a one-point front: the objectives do
    not conflict on that problem) are divided by ``scale`` instead, e.g. the objective's
    range over the feasible set (``grid_reference_front``'s ``feasible_range``), or by 1
    (raw units) without it. The reference front itself maps into [0, 1]; ``F`` may fall
    outside.
    """
    ref = _as_points(ref, "ref")
    F = _as_points(F, "F", ref.shape[1])
    ideal, span = _reference_bounds(ref, scale)
    return (F - ideal) / span


def _normalized_pair(
    F: ArrayLike, ref: ArrayLike, scale: ArrayLike | None = None
) -> tuple[np.ndarray, np.ndarray]:
    ref = _as_points(ref, "ref")
    F = _as_points(F, "F", ref.shape[1])
    ideal, span = _reference_bounds(ref, scale)
    return (F - ideal) / span, (ref - ideal) / span


def gd_paper(F: ArrayLike, ref: ArrayLike, scale: ArrayLike | None = None) -> float:
    """Paper GD (section 5.4): ``sqrt(sum_i d_i**2) / |P|`` on reference-normalised objectives.

    ``d_i`` is the Euclidean distance of approximation point ``F_i`` to its nearest point of
    the reference front ``ref``; dimensionless (normalised objective units; ``scale`` as in
    ``normalize_by_reference``). Every row of ``F`` counts: at equal distances the value
    falls as 1/sqrt(|P|), so a point given k times divides its share by sqrt(k) (``F``
    repeated twice scores GD / sqrt(2)). Pass distinct points (``np.unique(F, axis=0)``).
    """
    Fn, Rn = _normalized_pair(F, ref, scale)
    d = cdist(Fn, Rn).min(axis=1)
    return float(np.sqrt(np.sum(d**2)) / len(Fn))


def igd_paper(F: ArrayLike, ref: ArrayLike, scale: ArrayLike | None = None) -> float:
    """Paper IGD (section 5.4): ``sqrt(sum_j dh_j**2) / |P*|`` on reference-normalised objectives.

    ``dh_j`` is the Euclidean distance of reference point ``ref_j`` to its nearest point of
    the approximation ``F``; dimensionless (normalised objective units; ``scale`` as in
    ``normalize_by_reference``). Every row of ``ref`` counts (``ref`` repeated twice scores
    IGD / sqrt(2)): pass a front of distinct points (``reference_front``).
    """
    Fn, Rn = _normalized_pair(F, ref, scale)
    d = cdist(Rn, Fn).min(axis=1)
    return float(np.sqrt(np.sum(d**2)) / len(Rn))


def reference_front(F: ArrayLike) -> np.ndarray:
    """Non-dominated points of a set (pymoo's NDS), exact duplicates removed, rows sorted.

    Duplicates are dropped because IGD divides by the reference size: a repeated point
    would count twice.
    """
    F = _as_points(F, "F")
    front = NonDominatedSorting().do(F, only_non_dominated_front=True)
    return np.unique(F[front], axis=0)


def pymoo_indicators(
    F: ArrayLike,
    ref: ArrayLike,
    hv_ref_point: ArrayLike,
    normalize: bool = True,
    scale: ArrayLike | None = None,
) -> dict[str, float]:
    """pymoo's GD, IGD (mean distances) and HV beside the paper's GD/IGD, named apart.

    With ``normalize=True`` (default) pymoo's indicators are computed on the same
    reference-normalised objectives as the paper's, and ``hv_ref_point`` is given in that
    normalised space (e.g. 1.1 in every objective); with ``normalize=False`` they use the
    raw objectives and a raw ``hv_ref_point``. The paper's GD/IGD are always normalised.
    ``scale`` replaces the range of objectives in which the reference front has none (see
    ``normalize_by_reference``). ``igdp_pymoo`` is pymoo's IGD+ (Ishibuchi et al. 2015:
    only the part of each distance by which the approximation is worse counts, so an
    approximation point that dominates a reference point is 0 away from it).
    Keys: ``gd_paper``, ``igd_paper``, ``gd_pymoo``, ``igd_pymoo``, ``igdp_pymoo``, ``hv``,
    ``n_points``, ``n_ref``. Duplicate rows are not removed; they change the paper's
    sqrt-sum forms (see ``gd_paper``), so pass distinct points. ``normalize`` is True or
    False (anything else a TypeError); ``hv_ref_point`` and ``scale`` are real numbers (a
    string, bool or complex entry a TypeError, a wrong length or non-finite value a
    ValueError).
    """
    ref = _as_points(ref, "ref")
    F = _as_points(F, "F", ref.shape[1])
    # numbers only (strings were parsed as numbers); normalize True or False only ("no" or
    # "false" was read by its truth value and normalised)
    point = check_array(
        "hv_ref_point", hv_ref_point, (ref.shape[1],), f"a finite vector of length {ref.shape[1]}"
    )
    normalize = check_bool("normalize", normalize)
    if normalize:
        Fi, Ri = _normalized_pair(F, ref, scale)
    else:
        Fi, Ri = F, ref
    return {
        "gd_paper": gd_paper(F, ref, scale),
        "igd_paper": igd_paper(F, ref, scale),
        "gd_pymoo": float(GD(Ri)(Fi)),
        "igd_pymoo": float(IGD(Ri)(Fi)),
        "igdp_pymoo": float(IGDPlus(Ri)(Fi)),
        "hv": float(HV(ref_point=point)(Fi)),
        "n_points": len(F),
        "n_ref": len(ref),
    }


def check_grid_resolution(n: Any, refine: Any, n_name: str = "n") -> tuple[int, int]:
    """(n, refine) of a `grid_reference_front` call: ``n`` an integer >= 2, ``refine`` 0 (no
    finer pass) or an integer >= 4 (``linspace(-1, 1, refine)`` cells: 1 would step one cell
    down-left only, 2 and 3 land on coarse grid points only, so no finer pass); a TypeError
    (not an integer) or ValueError naming the field (``n_name`` for n)."""
    n = check_int(n_name, n, 2)
    refine = check_int("refine", refine, 0)
    if refine in (1, 2, 3):
        raise ValueError(
            "refine: must be 0 (no finer pass) or an integer >= 4 (1 steps one cell down-left "
            f"only, 2 and 3 land on the coarse grid only), got {refine}"
        )
    return n, refine


def _grid_bounds(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """The problem's bounds as finite float vectors with xl <= xu, else a ValueError."""
    try:
        xl = np.asarray(problem.xl, dtype=float).reshape(-1)
        xu = np.asarray(problem.xu, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        xl = xu = np.full(0, np.nan)
    if (
        xl.shape != (2,)
        or xu.shape != (2,)
        or not np.all(np.isfinite(xl) & np.isfinite(xu))
        or np.any(xl > xu)
    ):
        raise ValueError(
            "problem: grid_reference_front needs finite bounds xl <= xu for both variables, "
            f"got xl={problem.xl!r}, xu={problem.xu!r}"
        )
    return xl, xu


def grid_reference_front(
    problem: Problem, n: int = 401, refine: int = 11, chunk: int = 20000
) -> tuple[np.ndarray, np.ndarray, dict]:
    """The "true" front of a two-variable step problem by exhaustive grid search (SPEC 9).

    An ``n`` x ``n`` grid over the bounds, evaluated under the problem's own common random
    numbers; then a finer pass: around every point of the coarse feasible front, a
    ``refine`` x ``refine`` grid spanning one coarse cell either side. Returns the feasible
    non-dominated (X, F) and a dict recording the resolution, for the result's record,
    and ``feasible_range``: each objective's range (max - min) over the feasible points of
    the coarse grid, the scale for a one-point front (``normalize_by_reference``).

    Feasible is pymoo's default: every ``G <= 0`` and every ``|H| <= 1e-4``. The coarse and
    the finer points lie on one lattice (``refine - 1`` steps per coarse cell), so a point
    two refinement grids share is evaluated and kept once.

    ``n`` is an integer >= 2, ``refine`` 0 (no finer pass) or an integer >= 4, ``chunk``
    (points per evaluation call) an integer >= 1; the bounds must be finite; a grid with
    no feasible point is a ValueError, as there is no front to score against.
    """
    n, refine = check_grid_resolution(n, refine)
    chunk = check_int("chunk", chunk, 1)
    if problem.n_var != 2:
        raise ValueError(f"problem: grid_reference_front needs 2 variables, got {problem.n_var}")
    xl, xu = _grid_bounds(problem)
    # every point lies on one lattice of k fine steps per coarse cell, each variable's values
    # computed once: refinement grids of neighbouring front points then share their points
    # exactly (offsets added to each centre gave values an ulp apart, kept as two points)
    k = max(refine - 1, 1)
    axes = []
    for lo, hi in zip(xl, xu, strict=True):
        axis = np.linspace(lo, hi, (n - 1) * k + 1)
        axis[::k] = np.linspace(lo, hi, n)  # the coarse grid exactly
        axes.append(axis)

    def at(I):
        return np.column_stack([axes[0][I[:, 0]], axes[1][I[:, 1]]])

    ia, ib = np.meshgrid(np.arange(n) * k, np.arange(n) * k)
    I = np.column_stack([ia.ravel(), ib.ravel()])
    X = at(I)
    n_h = problem.n_eq_constr
    wanted = ["F"] + (["G"] if problem.n_ieq_constr else []) + (["H"] if n_h else [])

    def front_of(X):
        F = np.empty((len(X), problem.n_obj))
        G = np.zeros((len(X), problem.n_ieq_constr))
        H = np.zeros((len(X), n_h))
        for s in range(0, len(X), chunk):
            out = problem.evaluate(
                X[s : s + chunk], return_values_of=wanted, return_as_dictionary=True
            )
            F[s : s + chunk] = out["F"]
            if problem.n_ieq_constr:
                G[s : s + chunk] = np.reshape(out["G"], (-1, problem.n_ieq_constr))
            if n_h:
                H[s : s + chunk] = np.reshape(out["H"], (-1, n_h))
        # feasible as pymoo's defaults define it (|H| <= 1e-4), as for uavobs's algorithms
        feas = constraint_violation(G, H, len(X))[1]  # all True without constraints
        where = np.flatnonzero(feas)
        if len(where) == 0:
            return where, np.full(F.shape[1], np.nan), F
        front = NonDominatedFronts().do(F[where], only_non_dominated_front=True)
        return where[front], np.ptp(F[where], axis=0), F

    sel, f_range, F = front_of(X)
    if len(sel) == 0:
        raise ValueError(
            f"problem: no feasible point on the {n} x {n} grid over its bounds, so no "
            "reference front (a finer grid, larger n, may find one)"
        )
    Xc, Fc = X[sel], F[sel]
    n_eval = len(X)
    if refine:
        offs = np.arange(-(refine - 1), refine, 2)  # linspace(-1, 1, refine) cells, in steps
        du, dv = np.meshgrid(offs, offs)
        local = np.column_stack([du.ravel(), dv.ravel()])
        Ir = np.clip((I[sel][:, None, :] + local[None, :, :]).reshape(-1, 2), 0, (n - 1) * k)
        Xr = np.unique(np.vstack([Xc, at(Ir)]), axis=0)
        n_eval += len(Xr)
        sel, _, F = front_of(Xr)
        Xc, Fc = Xr[sel], F[sel]
    _, keep = np.unique(Fc, axis=0, return_index=True)
    keep = np.sort(keep)
    info = {
        "grid": n,
        "refine": refine,
        "n_evaluations": int(n_eval),
        "n_front": int(len(keep)),
        "feasible_range": [float(r) for r in f_range],
    }
    return Xc[keep], Fc[keep], info


def reference_scale(info: Mapping[str, Any]) -> np.ndarray | None:
    """The ``scale`` for scoring against a ``grid_reference_front`` front, from its ``info``.

    Each objective's range over the feasible grid (``info["feasible_range"]``), where it is
    positive and finite; 1 (raw units) for an objective that is constant over the feasible
    grid (or has no finite range), so that such an objective does not take the other's
    scale away. None when ``info`` has no ranges. Pass it to ``gd_paper``, ``igd_paper`` and
    ``pymoo_indicators``: it only matters when the reference front has no range in some
    objective (a one-point front). An ``info`` that is no mapping, or ranges that are no
    1-D list of numbers, are a TypeError; a negative range a ValueError.
    """
    if not isinstance(info, Mapping):
        raise TypeError(f"info: must be grid_reference_front's info dict, got {info!r}")
    given = info.get("feasible_range", [])
    raw = np.asarray([] if given is None else given)
    what = "a list of the objectives' ranges (numbers >= 0, NaN or inf)"
    # numbers only (strings were parsed as numbers, a 2-D list flattened); a negative range
    # is no range an evaluation gives (max - min), so a record that says one is refused
    if raw.size and (raw.dtype.kind not in "iuf" or raw.ndim != 1):
        raise TypeError(f"info['feasible_range']: must be {what}, got {given!r}")
    r = raw.astype(float)
    if r.size == 0:
        return None
    if np.any(r < 0):
        raise ValueError(f"info['feasible_range']: must be {what}, got {given!r}")
    return np.where(np.isfinite(r) & (r > 0), r, 1.0)
