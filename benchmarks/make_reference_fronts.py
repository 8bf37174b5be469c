"""Compute the suite's reference fronts that pymoo cannot give at 1000 points into benchmarks/data/.

SRN and MW3: the true fronts (below). ZDT3, MW1 and C2DTLZ2: pymoo's own analytic fronts
are right, but asked for 1000 candidates they give 997 (ZDT3: dominated region ends
removed), 450 and 540 points (MW1, C2DTLZ2: only the feasible candidates); here pymoo is
asked for 20001 candidates and the front thinned to exactly 1000 of them.

pymoo's fronts of these two problems are not the true fronts:

**SRN.** ``SRN.pareto_front`` uses the textbook Pareto set x1 = -2.5, x2 in [2.5, 14.79]
(f1 in [24.5, 212.4]). That set is only part of the front: the unique minimiser of f1 over
the feasible set is the foot of the perpendicular from (2, 1) onto the constraint line
x1 - 3 x2 + 10 = 0, x = (1.1, 3.7), F = (10.1, 2.61), which is therefore Pareto-optimal, and
the other end, the minimiser of f2, lies on the circle x1² + x2² = 225 near (-4.84, 14.20).
Here the front is traced by the epsilon-constraint method: for 3000 levels eps between the
two ends, minimise f1 subject to f2 <= eps and SRN's two constraints (SLSQP from several
starts, the previous solution always a candidate). Checked against the non-dominated set of
a 2001 x 2001 decision grid: no grid point may dominate a front point by more than 1e-6.

**MW3.** Its attainable objectives are (a, s - a) with a = x1 in [0, 1] and s = g >= 1 (g = 1
when every distance variable is at its optimum), feasible where both constraints hold; they
depend on (a, s) only. For a fixed a a smaller s dominates, so the front is, for each a, the
smallest feasible s >= 1 (here for 20001 values of a: a scan of s in [1, 1.3] at steps of
2.5e-5, then 60 bisections of the first feasible step, and more values of a where the front
falls steeply: `mw3_front`), reduced to its non-dominated points.
pymoo's front instead scales an infeasible point of the line f1 + f2 = 1 outwards by factors
of 1.001 until it is feasible, which leaves it up to 0.009 away from the true front, and some
of its points are dominated by true ones. Checked against 2e6 random feasible (a, s): none
may dominate a front point.

Each front is thinned to exactly 1000 distinct points spread by arc length in objectives
normalised by its ideal and nadir (`thin_by_arc_length`; every kept point is one of the
computed optima, none interpolated).

Usage: ``python benchmarks/make_reference_fronts.py`` (a few minutes).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from pymoo.indicators.igd import IGD
from pymoo.problems import get_problem
from scipy.optimize import minimize

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from uavobs._io import atomic_write_text  # noqa: E402
from uavobs.metrics import reference_front  # noqa: E402

DATA = REPO / "benchmarks" / "data"
N_LEVELS = 3000
N_POINTS = 1000
N_DENSE = 20001  # candidates asked of pymoo for ZDT3, MW1 and C2DTLZ2
BOUNDS = [(-20.0, 20.0)] * 2


def f1(x):
    return 2.0 + (x[0] - 2.0) ** 2 + (x[1] - 1.0) ** 2


def f2(x):
    return 9.0 * x[0] - (x[1] - 1.0) ** 2


CONSTRAINTS = [
    {"type": "ineq", "fun": lambda x: 225.0 - x[0] ** 2 - x[1] ** 2},
    {"type": "ineq", "fun": lambda x: 3.0 * x[1] - 10.0 - x[0]},
]
OPTIONS = {"ftol": 1e-14, "maxiter": 1000}


def feasible(x, cons, tol=1e-9) -> bool:
    return all(c["fun"](x) >= -tol for c in cons)


def trace_front() -> np.ndarray:
    """SRN: (f1, f2) of the epsilon-constraint optima, non-dominated and distinct."""
    end_f2 = min(
        (
            minimize(f2, s, constraints=CONSTRAINTS, bounds=BOUNDS, method="SLSQP", options=OPTIONS)
            for s in [(-14.0, 5.0), (-10.0, 10.0), (-5.0, 14.0), (0.0, 14.0)]
        ),
        key=lambda r: r.fun,
    ).x
    end_f1 = np.array([1.1, 3.7])
    points, x = [], end_f2
    for eps in np.linspace(f2(end_f2), f2(end_f1), N_LEVELS):
        cons = [*CONSTRAINTS, {"type": "ineq", "fun": lambda x, e=eps: e - f2(x)}]
        candidates = [x]  # the previous optimum stays feasible as eps grows
        for start in (x, end_f1, end_f2, (-2.5, 5.0), (-2.5, 12.0)):
            r = minimize(
                f1, start, constraints=cons, bounds=BOUNDS, method="SLSQP", options=OPTIONS
            )
            if feasible(r.x, cons):
                candidates.append(r.x)
        x = min(candidates, key=f1)
        points.append([f1(x), f2(x)])
    return reference_front(np.array(points))


def thin_by_arc_length(P: np.ndarray, n: int) -> np.ndarray:
    """Exactly n distinct points of P, spread by arc length in normalised objectives.

    P is sorted by f1 and normalised by its ideal and nadir; the arc length counts each step
    between neighbours, but a jump between two pieces of a disconnected front counts only
    as much as 10 median steps, so the gaps do not draw points. Each of n equally spaced
    arc-length positions takes the nearest point not taken yet (in order), so no two
    positions share one and every kept point is one of P's, none interpolated.
    """
    P = P[np.argsort(P[:, 0])]
    if len(P) < n:
        raise SystemExit(f"only {len(P)} optima to thin to {n}")
    Pn = (P - P.min(axis=0)) / np.ptp(P, axis=0)
    step = np.linalg.norm(np.diff(Pn, axis=0), axis=1)
    step = np.minimum(step, 10.0 * np.median(step))
    s = np.concatenate([[0.0], np.cumsum(step)])
    taken = np.zeros(len(P), dtype=bool)
    idx = []
    for target in np.linspace(0.0, s[-1], n):
        order = np.argsort(np.abs(s - target), kind="stable")
        i = order[np.argmax(~taken[order])]
        taken[i] = True
        idx.append(i)
    return P[np.sort(idx)]


def pymoo_dense_front(name: str, n: int) -> tuple[np.ndarray, str]:
    """pymoo's own analytic front of ``name`` asked for n candidates, non-dominated and distinct
    (ZDT3: n points over its 5 regions; MW1: f1 = linspace(0, 1, n), the feasible ones;
    C2DTLZ2: n Das-Dennis directions, the feasible ones), and how it was asked."""
    if name == "zdt3":
        return reference_front(get_problem("zdt3").pareto_front(n_points=n)), (
            f"pymoo's analytic front, {n} candidates over its 5 regions, dominated ends removed"
        )
    if name == "mw1":
        dirs = np.column_stack([np.linspace(0.0, 1.0, n), np.zeros(n)])
        return reference_front(get_problem("mw1").pareto_front(ref_dirs=dirs)), (
            f"pymoo's analytic front at f1 = linspace(0, 1, {n}), its feasible points"
        )
    if name == "c2dtlz2":
        from pymoo.util.ref_dirs import get_reference_directions

        dirs = get_reference_directions("das-dennis", 2, n_partitions=n - 1)
        return reference_front(get_problem("c2dtlz2", n_obj=2).pareto_front(ref_dirs=dirs)), (
            f"pymoo's analytic front at {n} Das-Dennis directions, its feasible points"
        )
    raise ValueError(name)


def check_dense(name: str, front: np.ndarray, dense: np.ndarray) -> str:
    """How far pymoo's 1000-candidate front and the dense one lie from the thinned front."""
    kw = {
        "zdt3": {"n_points": 1000},
        "mw1": {"ref_dirs": np.column_stack([np.linspace(0, 1, 1000), np.zeros(1000)])},
    }.get(name)
    if name == "c2dtlz2":
        from pymoo.util.ref_dirs import get_reference_directions

        kw = {"ref_dirs": get_reference_directions("das-dennis", 2, n_partitions=999)}
    problem = get_problem(name, n_obj=2) if name == "c2dtlz2" else get_problem(name)
    small = reference_front(problem.pareto_front(**kw))
    on = np.min(np.linalg.norm(dense[:, None] - front[None], axis=2), axis=0).max()
    if on > 0:
        raise SystemExit(f"{name}: a thinned point is not one of the dense front's")
    far = np.min(np.linalg.norm(small[:, None] - front[None], axis=2), axis=1).max()
    return (
        f"check: every point is one of the {len(dense)} dense optima; pymoo's 1000-candidate "
        f"front ({len(small)} points) lies at most {far:.3g} from this one"
    )


def mw3_violations(a: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """MW3's two constraints (pymoo form, <= 0 feasible) at f1 = a, f1 + f2 = s."""
    theta = 0.75 * np.pi * np.sqrt(2.0) * (s - 2.0 * a)
    return s - 1.05 - 0.45 * np.sin(theta) ** 6, 0.85 - s + 0.3 * np.sin(theta) ** 2


def mw3_min_s(A: np.ndarray) -> np.ndarray:
    """The smallest feasible s = f1 + f2 >= 1 of MW3 at each f1 = a of A: a scan of s in
    [1, 1.3] at steps of 2.5e-5, then 60 bisections of the first feasible step."""
    S = np.linspace(1.0, 1.3, 12001)
    first = np.empty(len(A))
    for i in range(0, len(A), 500):
        g0, g1 = mw3_violations(A[i : i + 500, None], S[None, :])
        ok = (g0 <= 0) & (g1 <= 0)
        if not ok.any(axis=1).all():
            raise SystemExit("MW3: some a has no feasible s in [1, 1.3]")
        first[i : i + 500] = S[ok.argmax(axis=1)]
    hi, lo = first.copy(), first - (S[1] - S[0])
    refine = first > 1.0  # s = 1 feasible: nothing smaller to find
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        g0, g1 = mw3_violations(A, mid)
        ok = (g0 <= 0) & (g1 <= 0)
        hi = np.where(refine & ok, mid, hi)
        lo = np.where(refine & ~ok, mid, lo)
    return hi


def mw3_front(n_a: int = 20001, rounds: int = 12) -> np.ndarray:
    """(f1, f2) of the smallest feasible s >= 1 for n_a values of a and, where the front
    falls steeply, more, non-dominated.

    Near a = 0.3822 and 0.8536 the front has a vertical tangent: f2 falls by 0.03 over
    2e-4 in f1, four steps of the even grid. Such steps (longer than twice the even grid's
    median step, in objectives normalised by the front's ideal and nadir) are split into
    as many even pieces as they are median steps long, and again, for up to ``rounds``
    rounds (each round's new a values on the same rule), so that the steep parts are
    sampled as densely by arc length as the rest and thinning does not take them for jumps.
    """
    A = np.linspace(0.0, 1.0, n_a)
    s = mw3_min_s(A)
    median = float(np.median(np.hypot(np.diff(A), np.diff(s - A))))
    for _ in range(rounds):
        step = np.hypot(np.diff(A), np.diff(s - A))
        long = np.flatnonzero(step > 2.0 * median)
        if len(long) == 0:
            break
        new = np.concatenate(
            [
                np.linspace(A[i], A[i + 1], int(min(np.ceil(step[i] / median), 1000)) + 1)[1:-1]
                for i in long
            ]
        )
        A = np.concatenate([A, new])
        s = np.concatenate([s, mw3_min_s(new)])
        order = np.argsort(A, kind="stable")
        A, s = A[order], s[order]
    return reference_front(np.column_stack([A, s - A]))


def check_srn(front: np.ndarray) -> str:
    g = np.linspace(-20.0, 20.0, 2001)
    X = np.column_stack([a.ravel() for a in np.meshgrid(g, g)])
    F, G = get_problem("srn").evaluate(X, return_values_of=["F", "G"])
    grid = reference_front(F[np.all(G <= 0, axis=1)])
    dominated = sum(bool(np.any(np.all(grid <= p - 1e-6, axis=1))) for p in front)
    if dominated:
        raise SystemExit(f"SRN: {dominated} front points are dominated by grid points")
    return (
        f"check: 2001 x 2001 decision-grid front ({len(grid)} points): IGD(grid -> this) "
        f"{float(IGD(front)(grid)):.4g}, front points dominated by a grid point by > 1e-6: 0"
    )


def check_mw3(front: np.ndarray) -> str:
    rng = np.random.default_rng(0)
    a = rng.uniform(0.0, 1.0, 2_000_000)
    s = 1.0 + rng.exponential(0.05, 2_000_000)
    g0, g1 = mw3_violations(a, s)
    F = reference_front(np.column_stack([a, s - a])[(g0 <= 0) & (g1 <= 0)])
    dominated = sum(bool(np.any(np.all(F <= p - 1e-9, axis=1))) for p in front)
    if dominated:
        raise SystemExit(f"MW3: {dominated} front points are dominated by random feasible ones")
    raw = get_problem("mw3").pareto_front(
        ref_dirs=np.column_stack([np.linspace(0, 1, 1000), np.zeros(1000)])
    )
    pymoo = reference_front(raw)
    gap = np.min(np.linalg.norm(front[:, None] - pymoo[None], axis=2), axis=1).max()
    beaten = sum(bool(np.any(np.all(front <= r - 1e-9, axis=1))) for r in pymoo)
    return (
        f"check: 2e6 random feasible (a, s): none dominates a front point; pymoo's front "
        f"({len(pymoo)} points) lies up to {gap:.3g} from this one, and {beaten} of its points "
        "are dominated by points of this one"
    )


def write_front(name: str, method: str, n_optima: int, front: np.ndarray, check: str) -> str:
    lines = [
        f"# {name} Pareto front, {method} (benchmarks/make_reference_fronts.py)",
        f"# {n_optima} optima, thinned to {len(front)} by arc length",
        f"# f1 in [{front[:, 0].min():.6g}, {front[:, 0].max():.6g}], "
        f"f2 in [{front[:, 1].min():.6g}, {front[:, 1].max():.6g}]",
        f"# {check}",
        "f1,f2",
        *(f"{a!r},{b!r}" for a, b in front.tolist()),
    ]
    path = DATA / f"{name.lower()}_front.csv"
    atomic_write_text(path, "\n".join(lines) + "\n")
    return f"wrote {path.relative_to(REPO)}: {len(front)} points; {lines[2][2:]}; {check}"


def main() -> None:
    P = trace_front()
    front = thin_by_arc_length(P, N_POINTS)
    print(write_front("SRN", "epsilon-constraint", len(P), front, check_srn(front)))
    P = mw3_front()
    front = thin_by_arc_length(P, N_POINTS)
    print(write_front("MW3", "smallest feasible g per f1", len(P), front, check_mw3(P)))
    for name in ("zdt3", "mw1", "c2dtlz2"):
        P, method = pymoo_dense_front(name, N_DENSE)
        front = thin_by_arc_length(P, N_POINTS)
        print(write_front(name.upper(), method, len(P), front, check_dense(name, front, P)))


if __name__ == "__main__":
    main()
