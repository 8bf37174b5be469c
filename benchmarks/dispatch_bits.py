"""Why per-seed values move between CPU models: numpy's SIMD dispatch, measured on one host.

numpy picks, at import, the widest SIMD code path the CPU supports for some of its kernels
(``numpy.show_runtime()``); ``NPY_DISABLE_CPU_FEATURES`` switches a level off. This script
runs the same seeded computations in two fresh interpreters, one on the host's default path
and one with its highest dispatched level switched off, and says which results stay equal
to the last bit:

* ``np.argsort`` (default quicksort) of an array with ties, and with ``kind="stable"``;
* float kernels (exp, log, cos, sqrt, matmul) on fixed random arrays;
* 40 closed-loop steps (MOO2) of each registry algorithm and of the IPOPT planner;
* one ZDT4 run (pop 100, 100 generations) of NSGA-II, NCMOWOA and MOEDO.

It needs a host with a dispatched level above numpy's baseline (this project's AMD EPYC
host dispatches X86_V3 over the X86_V2 baseline).

    python benchmarks/dispatch_bits.py
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

PROBE = r"""
import hashlib, json, warnings
import numpy as np
warnings.simplefilter("ignore")

def h(a):
    data = np.ascontiguousarray(np.asarray(a, dtype=float)).tobytes()
    return hashlib.sha256(data).hexdigest()[:12]

out = {}
rng = np.random.default_rng(0)
ties = rng.integers(0, 20, size=200).astype(float)
out["argsort, ties, default kind"] = h(np.argsort(ties))
out["argsort, ties, kind='stable'"] = h(np.argsort(ties, kind="stable"))
x = rng.random((300, 7))
out["float kernels (exp, log, cos, sqrt, matmul)"] = h(
    [np.exp(x).sum(), np.log(x).sum(), np.cos(7 * x).sum(), np.sqrt(x).sum(), (x @ x.T).sum()]
)
from uavobs import simulate
from uavobs.gradient import GradientPlanner
from uavobs.planners import ParetoPlanner
from uavobs.scenario import Scenario
sc = Scenario.paper()
for name in ("ncmowoa", "mopso", "nsga2", "moedo", "nsga3", "mopso_cd"):
    r = simulate(sc, ParetoPlanner(name, "separation"), seed=0, steps=40)
    out[f"closed loop, MOO2, {name}"] = h(r.controls)
r = simulate(sc, GradientPlanner("moo2"), seed=0, steps=40)
out["closed loop, MOO2, ipopt"] = h(r.controls)
from pymoo.optimize import minimize
from pymoo.problems import get_problem
from uavobs.algorithms import get_algorithm
p = get_problem("zdt4")
for name in ("nsga2", "ncmowoa", "moedo"):
    res = minimize(p, get_algorithm(name, pop_size=100), ("n_gen", 100), seed=1)
    out[f"ZDT4 run, {name}"] = h(res.F)
print(json.dumps(out))
"""


def _dispatched() -> list[str]:
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    return [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]


def _run(env_extra: dict[str, str]) -> dict[str, str]:
    env = {**os.environ, **env_extra}
    done = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    levels = _dispatched()
    if not levels:
        print("numpy dispatches nothing above its baseline on this host: nothing to compare")
        return
    top = levels[-1]
    print(f"numpy dispatched levels here: {levels}; comparing the default with {top} off")
    a = _run({})
    b = _run({"NPY_DISABLE_CPU_FEATURES": top})
    for key in a:
        print(f"{key:45s} {'same' if a[key] == b[key] else 'DIFFERS'}")


if __name__ == "__main__":
    from _common import run_recorded

    run_recorded(main)
