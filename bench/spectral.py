"""Spectral core benchmark: operator build, k = 20 / 128 eigenpairs, repeated Hamiltonian solves.

Writes ``bench/results/spectral.json``. For each shape (the 8 SHREC'16 null shapes and a few cuts):

* ``build_s``: time to read nothing, only to build W, mass, boundary, K, s (``operator_bundle``);
* ``eig_s``: one generalized eigen-solve per (k in {20, 128}, metric in {lbo, si}), Dirichlet,
  with the default solver (cholespy shift-invert + missed-eigenpair check), without the check,
  and with scipy ``eigsh``'s own shift-invert (splu) as the baseline in the same run;
* ``hamiltonian``: a sequence of ``--n-solves`` Hamiltonians (k = 20, regular metric, Dirichlet
  boundary) whose potential is a smooth step that moves a little between solves (like the
  alignment's iterations), solved by each strategy of :class:`mmpartial.spectra.HamiltonianSolver`
  plus the plain scipy baseline; per-solve seconds (mean over the warm solves 2..T, and the first),
  ratio to the baseline, and the largest relative eigenvalue error against a tol = 1e-12 reference.

With ``--threads`` the Hamiltonian part of two shapes is re-run in subprocesses with
``OPENBLAS_NUM_THREADS=1``, with the variable unset, and unset but with mmpartial's own
threadpoolctl limit (``mmpartial.spectra.BLAS_THREADS``, the default).

Command (as committed): ``nice -n 10 python bench/spectral.py --threads``
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mmpartial.cache import operator_bundle  # noqa: E402
from mmpartial.io import read_mesh  # noqa: E402
from mmpartial.spectra import HamiltonianSolver, generalized_eigs, safe_sigma  # noqa: E402

DATA = Path(os.environ.get("MMPARTIAL_DATA", REPO.parent / "shared" / "data")) / "shrec16"
NULL = ["cat", "centaur", "david", "dog", "horse", "michael", "victoria", "wolf"]
CUTS = ["cuts_david_shape_5", "cuts_dog_shape_12", "cuts_wolf_shape_3"]
# name -> HamiltonianSolver arguments; "+check" runs the missed-eigenpair recovery after ARPACK
STRATEGIES = {
    "cholespy": dict(factorization="cholespy", check=False),
    "splu": dict(factorization="splu", check=False),
    "cholespy_v0": dict(factorization="cholespy_v0", check=False),
    "lobpcg": dict(factorization="lobpcg", check=False),
    "cholespy+check": dict(factorization="cholespy", check=True),
    "cholespy_v0+check (default)": dict(factorization="cholespy_v0", check=True),
}


def timed(fn, *a, **kw):
    t = time.perf_counter()
    out = fn(*a, **kw)
    return out, time.perf_counter() - t


def baseline_eigs(Hff, mff, k, sigma, tol):
    """Plain scipy: ``eigsh`` shift-invert with its own (splu) factorization."""
    ev, X = sla.eigsh(Hff, k=k, M=sp.diags(mff).tocsc(), sigma=sigma, which="LM", tol=tol)
    return np.sort(ev), X


def potentials(bundle, n_solves, tau):
    """Smooth steps ``tau * sigmoid((x . d - c_t) / w)`` along the shape's longest axis, c_t moving."""
    V = bundle.V
    d = np.linalg.svd(V - V.mean(0), full_matrices=False)[2][0]
    x = (V - V.mean(0)) @ d
    span = x.max() - x.min()
    w = 0.03 * span
    for t in range(n_solves):
        c = x.min() + (0.45 + 0.1 * t / max(1, n_solves - 1)) * span
        yield tau / (1.0 + np.exp(-(x - c) / w))


def hamiltonian_bench(bundle, n_solves, k=20, tol=1e-6, rounds=2):
    pinned = bundle.boundary
    mass = bundle.mass
    ev0, _ = generalized_eigs(bundle.W, mass, k, pinned=pinned, tol=1e-10)
    tau = 5.0 * float(ev0[-1])
    vs = list(potentials(bundle, n_solves, tau))
    ref_solver = HamiltonianSolver(bundle.W, mass, k, pinned=pinned, tol=1e-12, factorization="cholespy")
    refs = [ref_solver.solve(v)[0] for v in vs]
    out = {"k": k, "tol": tol, "n_solves": n_solves, "tau": tau, "strategies": {}}

    def record(name, solve):
        times, err = [], 0.0
        for v, ref in zip(vs, refs):
            ev, dt = timed(solve, v)
            times.append(dt)
            err = max(err, float(np.max(np.abs(ev - ref) / np.abs(ref))))
        rec = out["strategies"].setdefault(name, {"rounds_per_solve_s": [], "max_rel_eval_err": 0.0})
        rec["rounds_per_solve_s"].append(float(np.mean(times[1:])))
        rec["first_s"] = min(rec.get("first_s", np.inf), times[0])
        rec["per_solve_s"] = min(rec["rounds_per_solve_s"])  # best round: least disturbed by other load
        rec["max_rel_eval_err"] = max(rec["max_rel_eval_err"], err)

    free = ~pinned
    Wff = bundle.W.tocsr()[free][:, free]
    mff = mass[free]
    for _ in range(rounds):  # strategies interleaved round by round, so slow drifts in load hit all
        record("scipy_eigsh_splu_baseline",
               lambda v: baseline_eigs(Wff + sp.diags(mff * v[free]), mff, k, safe_sigma(mff, v[free]), tol)[0])
        for name, kw in STRATEGIES.items():
            solver = HamiltonianSolver(bundle.W, mass, k, pinned=pinned, tol=tol, **kw)
            record(name, lambda v, s=solver: s.solve(v)[0])
    base = out["strategies"]["scipy_eigsh_splu_baseline"]["per_solve_s"]
    for rec in out["strategies"].values():
        rec["ratio_to_baseline"] = rec["per_solve_s"] / base
    return out


def shape_bench(path, n_solves):
    mesh = read_mesh(path, quiet=True)
    bundle, t_build = timed(operator_bundle, mesh)
    rec = {
        "shape": path.stem, "n_vertices": mesh.n_vertices, "n_faces": mesh.n_faces,
        "n_boundary": int(bundle.boundary.sum()), "build_s": t_build, "eig_s": {},
    }
    free = ~bundle.boundary
    Wff = bundle.W.tocsr()[free][:, free]
    for k in (20, 128):
        for metric in ("lbo", "si"):
            mass = bundle.metric_mass(metric)
            (ev, _), t = timed(generalized_eigs, bundle.W, mass, k, pinned=bundle.boundary)
            (_, _), t_nc = timed(generalized_eigs, bundle.W, mass, k, pinned=bundle.boundary, check=False)
            mff = mass[free]
            (evb, _), tb = timed(baseline_eigs, Wff, mff, k, safe_sigma(mff), 1e-8)
            rec["eig_s"][f"k{k}_{metric}"] = {
                "cholespy_s": t, "cholespy_nocheck_s": t_nc, "scipy_splu_baseline_s": tb, "ratio": t / tb,
                "max_rel_diff": float(np.max(np.abs(ev - evb) / np.abs(evb))),
            }
    rec["hamiltonian"] = hamiltonian_bench(bundle, n_solves)
    return rec


def machine():
    return {
        "platform": platform.platform(), "processor": platform.processor(), "cpu_count": os.cpu_count(),
        "python": sys.version.split()[0], "numpy": np.__version__, "scipy": __import__("scipy").__version__,
        "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS"),
        "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS"),
        "loadavg_start": list(os.getloadavg()), "niceness": os.nice(0),
    }


def thread_probe(shapes, n_solves):
    """Hamiltonian per-solve time (default strategy and baseline) with and without OPENBLAS_NUM_THREADS=1."""
    res = {}
    # "1": the environment variables set; "unset": OpenBLAS default threads, mmpartial's own limit
    # off; "unset_mmpartial_limit": the default a user gets (spectra.BLAS_THREADS = 1 via threadpoolctl)
    for setting in ("1", "unset", "unset_mmpartial_limit"):
        env = dict(os.environ)
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "MMPARTIAL_BLAS_THREADS"):
            env.pop(var, None)
        if setting == "1":
            env.update(OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
        if setting != "unset_mmpartial_limit":
            env["MMPARTIAL_BLAS_THREADS"] = "0"
        cmd = [sys.executable, __file__, "--probe", *shapes, "--n-solves", str(n_solves)]
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout
        res[f"threads_{setting}"] = json.loads(out.strip().splitlines()[-1])
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "spectral.json"))
    ap.add_argument("--n-solves", type=int, default=8)
    ap.add_argument("--shapes", nargs="*", default=None, help="subset of shape names")
    ap.add_argument("--threads", action="store_true", help="also compare OPENBLAS_NUM_THREADS=1 vs unset")
    ap.add_argument("--probe", nargs="*", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.probe is not None:
        rows = {}
        for name in args.probe:
            mesh = read_mesh(_path(name), quiet=True)
            h = hamiltonian_bench(operator_bundle(mesh), args.n_solves)
            rows[name] = {s: h["strategies"][s]["per_solve_s"]
                          for s in ("cholespy_v0+check (default)", "scipy_eigsh_splu_baseline")}
        print(json.dumps(rows))
        return 0
    names = args.shapes or NULL + CUTS
    t0 = time.perf_counter()
    result = {"command": "python " + " ".join([os.path.relpath(__file__, REPO)] + (argv or sys.argv[1:])),
              "machine": machine(), "shapes": []}
    for name in names:
        rec = shape_bench(_path(name), args.n_solves)
        h = rec["hamiltonian"]["strategies"]
        print(f"{name:>22} n={rec['n_vertices']:>5} build {rec['build_s']:.3f}s  "
              f"k20 {rec['eig_s']['k20_lbo']['cholespy_s']:.2f}s  k128 {rec['eig_s']['k128_lbo']['cholespy_s']:.2f}s  "
              + "  ".join(f"{s} {v['per_solve_s']:.3f}s" for s, v in h.items()), flush=True)
        result["shapes"].append(rec)
    if args.threads:
        result["threads"] = thread_probe(["david", "wolf"], args.n_solves)
    result["summary"] = summarize(result["shapes"])
    result["machine"]["loadavg_end"] = list(os.getloadavg())
    result["wall_s"] = time.perf_counter() - t0
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=1))
    print(json.dumps(result["summary"], indent=1))
    return 0


def _path(name):
    return DATA / ("cuts" if name.startswith("cuts_") else "null") / f"{name}.off"


def summarize(shapes):
    """Geometric-mean ratio to the baseline and worst error per strategy, over all shapes."""
    strategies = shapes[0]["hamiltonian"]["strategies"].keys()
    summ = {}
    for s in strategies:
        r = [x["hamiltonian"]["strategies"][s]["ratio_to_baseline"] for x in shapes]
        e = [x["hamiltonian"]["strategies"][s]["max_rel_eval_err"] for x in shapes]
        p = [x["hamiltonian"]["strategies"][s]["per_solve_s"] for x in shapes]
        summ[s] = {"geomean_ratio_to_baseline": float(np.exp(np.mean(np.log(r)))),
                   "mean_per_solve_s": float(np.mean(p)), "max_rel_eval_err": float(max(e))}
    for key in shapes[0]["eig_s"]:
        r = [x["eig_s"][key]["ratio"] for x in shapes]
        summ[f"eig_{key}_geomean_ratio"] = float(np.exp(np.mean(np.log(r))))
        summ[f"eig_{key}_mean_s"] = float(np.mean([x["eig_s"][key]["cholespy_s"] for x in shapes]))
    return summ


if __name__ == "__main__":
    sys.exit(main())
