"""Audit of MOPSO (Coello, Pulido & Lechuga 2004) on ZDT1: which detail costs the 0.01 IGD.

Issue 3 asks for median pymoo IGD <= 0.01 on ZDT1 (pop 100, 25,000 evaluations, seeds
1-3); uavobs' MOPSO gives 0.024. This script measures the module against variants, one
change at a time, each named after the source it follows:

* ``baseline``: ``uavobs.algorithms.MOPSO`` as shipped (Table 4: w 0.45, c1 = c2 = 1.2).
* ``mut_half_range``: the authors' C code (``psolib.h`` ``muta``) samples the mutated
  variable within range * p / 2, the paper's text within range * p (the module).
* ``sequential_rep``: the C code inserts newcomers into the repository one at a time
  (``search_insert2``; when full, a newcomer replaces the first member of the most
  crowded hypercube only if its own cube is less crowded); the module updates in a batch.
* ``horizon_ngen``: the C code's mutation horizon t < Gmax pM with Gmax = the number of
  cycles (the module: Gmax = n_gen - 1).
* ``paper_w04_c1``: the 2004 paper's own w = 0.4, c1 = c2 = 1 instead of Table 4's.
* ``no_mutation``, ``scalar_r`` (one r1, r2 per particle, as PlatEMO), ``clip_keep_v``
  (``MOPSO(bound_handling="clip")``: clip at the bounds and keep the velocity, instead of
  the 2004 rule "clip and multiply the velocity by -1"): not the published algorithm, for
  information.

Sources read: the authors' MOPSO C code (``ivanchaman/MOPSOhv``, ``MOPSO/mainlib.h``,
``psolib.h``, ``variables.h``, ``main.cpp``) and a 2007 C++ port (``PAL-ULL/software-metco``
``MOPSO/MOPSO.cpp``). Only ``clip_keep_v`` reaches the target. Each row also prints the
repository's median g(x) - 1 (ZDT1's distance function, 0 on the front): the gap is
convergence of the distance variables to their bound x_i = 0, not spread.

    python benchmarks/mopso_audit.py [--seeds 1,2,3] [VARIANT ...]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pymoo.core.population import Population
from pymoo.indicators.gd import GD
from pymoo.indicators.igd import IGD
from pymoo.optimize import minimize
from pymoo.problems import get_problem

import uavobs.algorithms.mopso as M

orig_mut = M.mopso_mutation
orig_bounds = M.enforce_bounds


def mut_half(X, xl, xu, t, n_iter, rate, rng):
    # the authors' C code (psolib.h muta): rango = range * p / 2
    return orig_mut(X, xl, xu, t, n_iter, rate, rng, range_scale=0.5)


def no_mut(X, *a, **k):
    return np.array(X, dtype=float, copy=True)


class ScalarR(M.MOPSO):
    """r1, r2 one scalar per particle (PlatEMO style), for information only."""

    def _infill(self):
        rng = self.random_state
        X, V = self.pop.get("X"), np.array(self.pop.get("V"), dtype=float)
        P = self.pbest.get("X")
        L = self.repository.get("X")[M.select_leaders(self.repository_labels, len(X), rng)]
        r1, r2 = rng.random((len(X), 1)), rng.random((len(X), 1))
        V = self.w * V + self.c1 * r1 * (P - X) + self.c2 * r2 * (L - X)
        X, V = M.enforce_bounds(X + V, V, self.xl, self.xu)
        t = self.n_iter - 2
        X = M.mopso_mutation(X, self.xl, self.xu, t, self.max_iter, self.mutation_rate, rng)
        self._pending_V = V
        from pymoo.core.population import Population

        return Population.new(X=X, V=V)


class HorizonG(M.MOPSO):
    """mutation horizon Gmax = n_gen (C: t < Gmax*pM with Gmax cycles) instead of n_gen - 1."""

    def _horizon(self, swarm_size=None):
        # MOPSO resolves its horizon again at every flight (`current_horizon`), so the +1
        # goes on what it returns, not on the max_iter set at setup
        return super()._horizon(swarm_size) + 1


VARIANTS = {
    "baseline": (M.MOPSO, {}, None),
    "mut_half_range": (M.MOPSO, {}, ("mopso_mutation", mut_half)),
    "paper_w04_c1": (M.MOPSO, dict(w=0.4, c1=1.0, c2=1.0), None),
    "horizon_ngen": (HorizonG, {}, None),
    "scalar_r": (ScalarR, {}, None),
    "no_mutation": (M.MOPSO, {}, ("mopso_mutation", no_mut)),
    "clip_keep_v": (M.MOPSO, {"bound_handling": "clip"}, None),
    "paper_w04_c1+mut_half": (M.MOPSO, dict(w=0.4, c1=1.0, c2=1.0), ("mopso_mutation", mut_half)),
}


class SeqRep(M.MOPSO):
    def _update_repository(self, candidates):
        F_c = candidates.get("F")
        if len(self.repository) == 0:
            # initial: non-dominated set of the swarm (search_insert + delPartDom)
            keep = M.feasible_first_front(F_c, np.zeros(len(F_c)))
            self._members = [candidates[i] for i in keep]
            self._rebuild_grid()
        else:
            nd = self.n_divisions
            for k in range(len(candidates)):
                f = F_c[k]
                RF = np.array([m.F for m in self._members])
                if np.any(M.dominates(RF, f[None, :].repeat(len(RF), 0))):
                    continue
                # remove members the newcomer dominates or equals
                gone = np.all(f <= RF, axis=1)
                self._members = [m for m, g in zip(self._members, gone, strict=True) if not g]
                self._pos = self._pos[~gone]
                idx, inside = M.hypercube_indices(f[None, :], self.grid_lower, self.grid_width, nd)
                if len(self._members) < self.repository_size:
                    self._members.append(candidates[k])
                    if inside[0]:
                        self._pos = np.vstack([self._pos, idx]) if len(self._pos) else idx
                    else:
                        self._rebuild_grid()
                else:
                    labels = M.cube_labels(self._pos)
                    counts = np.bincount(labels)
                    crowd = int(np.argmax(counts))
                    # first member (storage order) of the most crowded cube, as the C code
                    l = int(np.flatnonzero(labels == crowd)[0])
                    if not inside[0]:
                        self._members[l] = candidates[k]
                        self._rebuild_grid()
                    else:
                        same = np.all(self._pos == idx[0], axis=1)
                        if same.sum() < counts[crowd]:
                            self._members[l] = candidates[k]
                            self._pos[l] = idx[0]
        self.repository = Population.create(*self._members)
        self.repository_labels = M.cube_labels(self._pos)
        self._repository_feasible = True

    def _rebuild_grid(self):
        F = np.array([m.F for m in self._members])
        self.grid_lower, self.grid_width = M.grid_bounds(F, self.n_divisions)
        self._pos, _ = M.hypercube_indices(F, self.grid_lower, self.grid_width, self.n_divisions)


VARIANTS["sequential_rep"] = (SeqRep, {}, None)
VARIANTS["sequential_rep+mut_half"] = (SeqRep, {}, ("mopso_mutation", mut_half))


def run(name: str, seeds: list[int]) -> str:
    """One variant on ZDT1 (pop 100, 250 generations): IGD per seed, median, GD median."""
    cls, kw, patch = VARIANTS[name]
    M.mopso_mutation, M.enforce_bounds = orig_mut, orig_bounds
    try:
        if patch:
            setattr(M, patch[0], patch[1])
        problem = get_problem("zdt1")
        pf = problem.pareto_front(n_pareto_points=1000)
        igd, gd = IGD(pf), GD(pf)
        t0 = time.perf_counter()
        res = [minimize(problem, cls(pop_size=100, **kw), ("n_gen", 250), seed=s) for s in seeds]
    finally:
        M.mopso_mutation, M.enforce_bounds = orig_mut, orig_bounds
    v = [igd(r.F) for r in res]
    g = [gd(r.F) for r in res]
    # ZDT1's distance to the front in decision space: g(x) - 1 = 9 mean(x_2..x_30)
    dist = np.median(np.concatenate([9 * r.opt.get("X")[:, 1:].mean(axis=1) for r in res]))
    q25, q50, q75 = np.percentile(v, [25, 50, 75])
    return (
        f"{name:24s} IGD median {q50:.4f} IQR [{q25:.4f}, {q75:.4f}] | GD median "
        f"{np.median(g):.4f} | repository g-1 median {dist:.4f} | per seed "
        + ", ".join(f"{x:.4f}" for x in v)
        + f" ({time.perf_counter() - t0:.0f} s)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("variants", nargs="*", default=list(VARIANTS))
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    print(f"ZDT1, pop 100, 250 generations (25,000 evaluations), seeds {seeds}")
    for name in args.variants:
        print(run(name, seeds), flush=True)


if __name__ == "__main__":
    from _common import run_recorded

    run_recorded(main)
