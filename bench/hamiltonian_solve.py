"""Repeated Hamiltonian eigen-solve: the default HamiltonianSolver strategy vs scipy's shift-invert eigsh.

Writes ``bench/results/hamiltonian_solve.json``. For SHREC'16 null shapes at full resolution
(about 10k vertices) and decimated to about 1.5k (``mmpartial.decimate.decimate``), both metrics
(regular mass, scale-invariant mass), Dirichlet boundary, k = 20, tol 1e-6: a sequence of
``--n-solves`` potentials like the alignment's (a smooth step of height 20 lambda_k, the range of
``c mu_k (tanh x + 1)`` with c = 10, moving a little along the shape's main axis between solves),
solved by

* ``scipy_eigsh_splu_baseline``: ``eigsh(H, k, M=M, sigma=sigma)`` with scipy's own splu, and
* each HamiltonianSolver strategy in ``STRATEGIES`` (the default ``ldl_v0`` with its
  missed-eigenpair check first),

interleaved round by round (``--rounds``), so load drifts of the shared machine hit all alike.
Per strategy: seconds per solve (mean over the warm solves 2..T of the best round), the first
solve, the constructor (symbolic analysis), the ratio to the baseline, and the largest relative
eigenvalue difference to the baseline and to a tol = 1e-12 reference.

Command (as committed, about 2.5 min): ``nice -n 5 python bench/hamiltonian_solve.py --shapes david dog cat --n-solves 12 --rounds 3``
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mmpartial.cache import operator_bundle  # noqa: E402
from mmpartial.decimate import decimate  # noqa: E402
from mmpartial.io import read_mesh  # noqa: E402
from mmpartial.spectra import HamiltonianSolver, blas_threads_limit, generalized_eigs, safe_sigma  # noqa: E402

DATA = Path(os.environ.get("MMPARTIAL_DATA", REPO.parent / "shared" / "data")) / "shrec16" / "null"
STRATEGIES = {
    "ldl_v0+check (default)": dict(factorization="ldl_v0", check=True),
    "ldl+check": dict(factorization="ldl", check=True),
    "ldl_v0": dict(factorization="ldl_v0", check=False),
    "cholespy_v0+check (previous default)": dict(factorization="cholespy_v0", check=True),
}
BASE = "scipy_eigsh_splu_baseline"


def potentials(bundle, mass, n_solves, k):
    lam_k = float(generalized_eigs(bundle.W, mass, k, pinned=bundle.boundary, tol=1e-10)[0][-1])
    V = bundle.V - bundle.V.mean(0)
    x = V @ np.linalg.svd(V, full_matrices=False)[2][0]
    span = x.max() - x.min()
    return [20 * lam_k / (1 + np.exp(-(x - (x.min() + (0.45 + 0.1 * t / max(1, n_solves - 1)) * span)) / (0.03 * span)))
            for t in range(n_solves)]


def run_case(bundle, metric, n_solves, rounds, k=20, tol=1e-6):
    mass = bundle.metric_mass(metric)
    pinned = bundle.boundary
    free = ~pinned
    Wff, mff = bundle.W.tocsr()[free][:, free], mass[free]
    vs = potentials(bundle, mass, n_solves, k)
    ref_solver = HamiltonianSolver(bundle.W, mass, k, pinned=pinned, tol=1e-12, factorization="cholespy")
    refs = [ref_solver.solve(v)[0] for v in vs]

    def baseline(v):
        vf = v[free]
        with blas_threads_limit():  # the same BLAS thread limit as the solver's
            ev = sla.eigsh(Wff + sp.diags(mff * vf), k=k, M=sp.diags(mff).tocsc(), sigma=safe_sigma(mff, vf),
                           which="LM", tol=tol, return_eigenvectors=False)
        return np.sort(ev)

    out = {"metric": metric, "k": k, "tol": tol, "n_solves": n_solves, "strategies": {}}
    base_evals = None
    for _ in range(rounds):
        todo = [(BASE, None)] + list(STRATEGIES.items())
        for name, kw in todo:
            t0 = time.perf_counter()
            solve = baseline if kw is None else HamiltonianSolver(bundle.W, mass, k, pinned=pinned, tol=tol, **kw).solve
            t_init = time.perf_counter() - t0
            times, evs = [], []
            for v in vs:
                t = time.perf_counter()
                ev = solve(v)
                times.append(time.perf_counter() - t)
                evs.append(ev if kw is None else ev[0])
            if kw is None:
                base_evals = evs
            rec = out["strategies"].setdefault(name, {"rounds_per_solve_s": [], "max_rel_diff_to_baseline": 0.0,
                                                      "max_rel_err_vs_tol1e-12": 0.0})
            rec["rounds_per_solve_s"].append(float(np.mean(times[1:])))
            rec["per_solve_s"] = min(rec["rounds_per_solve_s"])
            rec["first_solve_s"] = min(rec.get("first_solve_s", np.inf), times[0])
            rec["constructor_s"] = min(rec.get("constructor_s", np.inf), t_init)
            rec["max_rel_diff_to_baseline"] = max(rec["max_rel_diff_to_baseline"], max(
                float(np.max(np.abs(e - b) / np.abs(b))) for e, b in zip(evs, base_evals)))
            rec["max_rel_err_vs_tol1e-12"] = max(rec["max_rel_err_vs_tol1e-12"], max(
                float(np.max(np.abs(e - r) / np.abs(r))) for e, r in zip(evs, refs)))
    base = out["strategies"][BASE]["per_solve_s"]
    for rec in out["strategies"].values():
        rec["ratio_to_baseline"] = rec["per_solve_s"] / base
        rec["speedup_vs_baseline"] = base / rec["per_solve_s"]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "hamiltonian_solve.json"))
    ap.add_argument("--shapes", nargs="*", default=["david", "dog", "cat"])
    ap.add_argument("--coarse", type=int, default=1500, help="decimation target (vertices)")
    ap.add_argument("--n-solves", type=int, default=12)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    t_start = time.perf_counter()
    result = {
        "command": "nice -n 5 python " + " ".join([os.path.relpath(__file__, REPO)] + (argv or sys.argv[1:])),
        "note": "2-CPU machine shared with other engineers' training jobs while measuring: absolute times "
                "are inflated and noisy; the ratio to the baseline measured in the same run is what counts.",
        "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count(), "python": sys.version.split()[0],
                    "numpy": np.__version__, "scipy": __import__("scipy").__version__,
                    "qdldl": __import__("importlib.metadata").metadata.version("qdldl"),
                    "loadavg_start": list(os.getloadavg()), "niceness": os.nice(0)},
        "cases": [],
    }
    for name in args.shapes:
        full = read_mesh(DATA / f"{name}.off", quiet=True)
        for mesh in (decimate(full, n_vertices=args.coarse).coarse, full):
            bundle = operator_bundle(mesh)
            for metric in ("lbo", "si"):
                rec = run_case(bundle, metric, args.n_solves, args.rounds)
                rec.update(shape=name, n_vertices=bundle.n, n_free=int((~bundle.boundary).sum()))
                s = rec["strategies"]
                print(f"{name:>8} n={bundle.n:>5} {metric:>3}  baseline {s[BASE]['per_solve_s'] * 1e3:7.1f} ms  "
                      + "  ".join(f"{k} {v['per_solve_s'] * 1e3:.1f} ms ({v['speedup_vs_baseline']:.2f}x, "
                                  f"diff {v['max_rel_diff_to_baseline']:.1e})" for k, v in s.items() if k != BASE),
                      flush=True)
                result["cases"].append(rec)
    summary = {}
    for size in ("coarse", "full"):
        cases = [c for c in result["cases"] if (c["n_vertices"] < 5000) == (size == "coarse")]
        for strat in STRATEGIES:
            sp_ = [c["strategies"][strat]["speedup_vs_baseline"] for c in cases]
            summary[f"{size}/{strat}"] = {
                "n_vertices": sorted({c["n_vertices"] for c in cases}),
                "geomean_speedup_vs_baseline": float(np.exp(np.mean(np.log(sp_)))),
                "min_speedup_vs_baseline": float(min(sp_)),
                "max_rel_diff_to_baseline": float(max(c["strategies"][strat]["max_rel_diff_to_baseline"] for c in cases)),
            }
    result["summary"] = summary
    result["machine"]["loadavg_end"] = list(os.getloadavg())
    result["wall_s"] = time.perf_counter() - t_start
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=1))
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
