"""Values computed here without the code under test, for lines a mutation review found that
no other test guarded (a flipped constant, a dropped wrap, an off-by-one in a schedule).

Each test names what it pins; the expected values come from a hand computation, a
replay through the public filter, or numpy written out in the test.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from conftest import FixedPlanner
from pymoo.core.problem import Problem
from pymoo.optimize import minimize
from pymoo.problems import get_problem

from uavobs import Scenario
from uavobs.estimation import BiasEKF, BiasUKF, measurement_jacobian
from uavobs.planners import GridPlanner
from uavobs.sensing import wrap
from uavobs.simulation import simulate


def test_series_radius_is_the_truncation_rule():
    from uavobs.observability import series_radius

    # the largest |uv| at which 128 terms keep the remainder below 1e-17 / 2, capped at
    # sqrt(129 / 2)
    r = min(math.exp((math.log(1e-17 / 2) + math.lgamma(129)) / 256), math.sqrt(129 / 2))
    assert series_radius() == pytest.approx(r, rel=1e-12)


def test_measurement_jacobian_by_hand_close_to_the_target():
    # rho² = 0.25: H = [-(dy)/rho², dx/rho², 1] with dx = -0.5, dy = 0
    H = measurement_jacobian(np.array([1.0, 1.0, 0.0]), np.array([1.5, 1.0]))
    np.testing.assert_allclose(np.ravel(H), [0.0, -2.0, 1.0], atol=1e-15)


def test_ukf_update_equals_sigma_points_written_out():
    # kappa = 1 far from linear (P large against the range), so the centre weight matters
    x0, P = np.array([106.0, 106.0, 0.0]), np.diag([400.0, 100.0, 0.01])
    pos, z, R = np.zeros(2), 0.8, math.radians(0.5) ** 2
    n, k = 3, 1.0
    L = np.linalg.cholesky((n + k) * P)
    chi = [x0] + [x0 + L[:, i] for i in range(n)] + [x0 - L[:, i] for i in range(n)]
    w = np.array([k / (n + k)] + [0.5 / (n + k)] * (2 * n))
    hz = np.array([math.atan2(c[1] - pos[1], c[0] - pos[0]) + c[2] for c in chi])
    zm = w @ hz
    Pzz = w @ (hz - zm) ** 2 + R
    Pxz = sum(wi * (c - x0) * (hi - zm) for wi, c, hi in zip(w, chi, hz, strict=True))
    ukf = BiasUKF(x0, P, R, kappa=1.0)
    _, S = ukf.update(z, pos)
    assert S == pytest.approx(Pzz, rel=1e-10)
    np.testing.assert_allclose(ukf.x, x0 + Pxz / Pzz * (z - zm), rtol=1e-9)


def test_run_nis_and_nees_equal_a_replay_of_the_filter():
    sc = Scenario.paper()
    run = simulate(sc, FixedPlanner([20.0, 0.1]), seed=4, steps=30)
    truth = np.array([*sc.target, sc.bias])
    err = run.estimates - truth
    err[:, 2] = wrap(err[:, 2])
    nees = [e @ np.linalg.solve(P, e) for e, P in zip(err, run.covariances, strict=True)]
    np.testing.assert_allclose(run.nees, nees, rtol=1e-12)
    ekf = BiasEKF(
        x=np.array(sc.estimate_start), P=sc.P0, R=sc.R, Qx=np.diag(sc.state_process_noise)
    )
    nis = []
    for z, p in zip(run.measurements, run.positions[1:], strict=True):
        y, S = ekf.step(z, p)
        nis.append(y * y / S)
    np.testing.assert_allclose(run.nis, nis, rtol=1e-12)
    assert 0.5 < np.mean(run.nis) < 5.0  # about 1 for a consistent filter, not 3e-6


def test_bias_error_wraps_a_drawn_estimate_far_from_the_truth():
    # the bias std 10 rad: the drawn initial bias is more than pi from the truth
    sc = Scenario.paper().replace(estimate_cov_start=(225.0, 225.0, 100.0))
    for seed in range(20):
        run = simulate(
            sc, GridPlanner("separation", n=5), seed=seed, steps=1, initial_estimate="random"
        )
        e = run.estimates[0, 2] - sc.bias
        if abs(e) > math.pi:
            break
    else:
        pytest.fail("no seed drew an estimate more than pi from the truth")
    expected = abs((e + math.pi) % (2 * math.pi) - math.pi)
    assert run.bias_error[0] == pytest.approx(expected, abs=1e-12)
    assert run.bias_error[0] <= math.pi


def test_pcrlb_after_one_step_by_hand():
    from uavobs.pcrlb import pcrlb_localization

    sc = Scenario.paper()
    # the estimate-free bound: J1 = J0 + H1ᵀH1 / R at the first measurement position
    # (0, 300), with the target at (300, 300): H1 = [0, 1/300, 1]
    pos = np.array([[20.0, 20.0], [0.0, 300.0], [300.0, 0.0]])
    J0 = np.diag([1 / 15**2, 1 / 15**2, 1 / 0.1**2])
    H1 = np.array([0.0, 1 / 300, 1.0])
    B1 = np.linalg.inv(J0 + np.outer(H1, H1) / sc.R)
    assert pcrlb_localization(pos, sc)[1] == pytest.approx(math.sqrt(B1[0, 0] + B1[1, 1]))


def test_rmse_ratio_is_the_ratio_of_means():
    from uavobs.pcrlb import pcrlb, rmse_ratio

    sc = Scenario.paper()
    runs = [
        simulate(sc, FixedPlanner(u), seed=s, steps=10)
        for s, u in ((0, [20, 0.1]), (1, [40, -0.3]))
    ]
    e2 = np.array([r.localization_error**2 for r in runs])
    tr = np.array([(lambda B: B[:, 0, 0] + B[:, 1, 1])(pcrlb(r)) for r in runs])
    np.testing.assert_allclose(rmse_ratio(runs), np.sqrt(e2.mean(0) / tr.mean(0)), rtol=1e-12)


class _Offset(Problem):
    """A front at x1 = 0.36, between the coarse grid points 0.3 and 0.4."""

    def __init__(self, n_ieq_constr=0):
        super().__init__(n_var=2, n_obj=2, n_ieq_constr=n_ieq_constr, xl=0.0, xu=1.0)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = np.column_stack([X[:, 0], 1 - np.sqrt(X[:, 0]) + (X[:, 1] - 0.36) ** 2])
        if self.n_ieq_constr:
            out["G"] = 0.5 - X[:, :1]


class _Line(Problem):
    def __init__(self):
        super().__init__(n_var=2, n_obj=2, xl=0.0, xu=1.0)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = np.column_stack([X[:, 0], 1 - X[:, 0]])  # x1 unused: copies of each F


def test_grid_reference_front_refines_both_ways_keeps_the_boundary_and_drops_copies():
    from uavobs.metrics import grid_reference_front

    X, _, _ = grid_reference_front(_Offset(), n=11, refine=11)
    assert np.abs(X[:, 1] - 0.36).max() < 1e-12  # refined across the grid point, not one way
    _, F, _ = grid_reference_front(_Offset(1), n=11, refine=0)
    assert F[:, 0].min() == 0.5  # G = 0 is feasible
    _, F, info = grid_reference_front(_Line(), n=5, refine=0)
    assert len(F) == info["n_front"] == 5  # 25 grid points, 5 distinct objective vectors


def test_pick_breaks_ties_by_the_smaller_absolute_turn_rate():
    from uavobs.gradient import _pick

    assert _pick(np.array([[20.0, -0.2], [20.0, 0.1]]), np.zeros(2)) == 1


def test_constraint_violation_sums_the_constraints():
    from uavobs.algorithms.ncmowoa import constraint_violation

    cv = constraint_violation(np.array([[1.0, 2.0, -1.0]]), None, 1)
    assert np.ravel(cv)[0] == 3.0


def test_mopso_flight_equals_the_velocity_rule_by_hand():
    from uavobs.algorithms.mopso import MOPSO, select_leaders

    p = get_problem("zdt1", n_var=4)
    alg = MOPSO(pop_size=8, mutation_rate=0.0, n_iter=5)
    alg.setup(p, seed=3)
    pop = alg.ask()
    alg.evaluator.eval(p, pop)
    alg.tell(infills=pop)
    for _ in range(2):
        X, V, P = alg.pop.get("X"), alg.pop.get("V").astype(float), alg.pbest.get("X")
        g = copy.deepcopy(alg.random_state)  # the draws the flight will make
        L = alg.repository.get("X")[select_leaders(alg.repository_labels, len(X), g)]
        r1, r2 = g.random(X.shape), g.random(X.shape)
        V1 = 0.45 * V + 1.2 * r1 * (P - X) + 1.2 * r2 * (L - X)
        off = alg.ask()
        np.testing.assert_allclose(off.get("X"), np.clip(X + V1, p.xl, p.xu), rtol=0, atol=1e-15)
        alg.evaluator.eval(p, off)
        alg.tell(infills=off)


def test_mopso_mutation_and_moedo_schedules_start_at_iteration_zero(monkeypatch):
    import uavobs.algorithms.moedo as moedo_mod
    import uavobs.algorithms.mopso as mopso_mod

    p = get_problem("zdt1", n_var=5)
    seen = []
    mutation = mopso_mod.mopso_mutation

    def spy(X, xl, xu, t, n_iter, *args, **kwargs):
        seen.append((t, n_iter))
        return mutation(X, xl, xu, t, n_iter, *args, **kwargs)

    monkeypatch.setattr(mopso_mod, "mopso_mutation", spy)
    minimize(p, mopso_mod.MOPSO(pop_size=10), ("n_gen", 4), seed=1)
    assert seen == [(0, 3), (1, 3), (2, 3)]

    d_seen = []
    step = moedo_mod.edo_step

    def spy_step(winners, memoryless, is_winner, f, d, *args):
        d_seen.append(d)
        return step(winners, memoryless, is_winner, f, d, *args)

    monkeypatch.setattr(moedo_mod, "edo_step", spy_step)
    minimize(p, moedo_mod.MOEDO(pop_size=10), ("n_gen", 4), seed=1)
    np.testing.assert_allclose(d_seen, [2 / 3, 1 / 3, 0.0], atol=1e-15)  # d = 1 - t / Tp


def test_moedo_matlab_variant_sorts_winners_by_violation_then_f1(monkeypatch):
    import uavobs.algorithms.moedo as moedo_mod

    p = get_problem("zdt1", n_var=5)
    alg = moedo_mod.MOEDO(pop_size=10, variant="matlab")
    alg.setup(p, termination=("n_gen", 4), seed=1)
    for _ in range(2):  # the initial population, then one generation
        pop = alg.ask()
        alg.evaluator.eval(p, pop)
        alg.tell(infills=pop)
    F, CV, X = alg.pop.get("F"), alg.pop.get("CV")[:, 0], alg.pop.get("X")
    winners = X[np.lexsort((F[:, 0], CV))]
    is_winner = np.all(alg.memoryless == winners, axis=1)
    seen = []
    step = moedo_mod.edo_step

    def spy_step(w, memoryless, flags, *args):
        seen.append((w.copy(), np.array(flags).copy()))
        return step(w, memoryless, flags, *args)

    monkeypatch.setattr(moedo_mod, "edo_step", spy_step)
    alg.ask()
    np.testing.assert_array_equal(seen[0][0], winners)
    np.testing.assert_array_equal(seen[0][1], is_winner)
    assert 0 < is_winner.sum() < len(is_winner)  # the test can tell a constant answer
