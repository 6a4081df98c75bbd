"""A refinement that moves the binary region itself to match the partial's exact spectra (issue 13, item 4).

    python experiments/region_descent.py run --set validation --init shot [--limit N]   # resumable
    python experiments/region_descent.py summary

``experiments/region_spectra_selection.py`` found that the *exact* Dirichlet spectrum of a binary
region (LBO and SI-LBO, k = 20 each; the region's interior vertices free, every other vertex
pinned) puts the true region below every one of the 41 converged multi-start regions on 27 of the
32 nested validation pairs (median relative eigenvalue error 0.14 against 0.20 for the best start),
while the potential-based costs do not (the truth was cheaper than every start by the binary-mask
cost in 50 of 120 CUTS shapes). This tries to descend that exact cost from a given region:

* state: a vertex mask R on the working full shape (``RefineConfig.n_work`` vertices); cost
  ``E(R) = sum over {LBO, SI} of mean_i |lambda_i(R) - mu_i| / mu_i`` (mu: the partial's Dirichlet
  eigenvalues at the working density, as the alignment's targets);
* moves: the boundary ring (vertices of R next to the outside, and outside vertices next to R) is
  split into ``segments`` pieces by k-means on their positions; each piece can grow (its outside
  vertices join) or shrink (its inside vertices leave); every move is evaluated exactly and the best
  improving one is taken; when none improves, the pieces are split finer (up to ``max_segments``);
* no ground truth anywhere; the IoU is recorded for evaluation only.

Initial regions: ``shot`` (the full multi-start's SHOT choice, from the masks of
``experiments/multistart_selection.py``, ``runs/multistart_selection/<set>``) or ``oracle`` (its
best start by IoU: how far the descent carries a good region) or ``truth`` (the ground truth itself:
how far the cost's minimum lies from the truth); both are evaluation aids, not methods.
Choices are made on ``validation`` (nested validation pairs, no CUTS partial). Per pair:
``runs/region_descent/<set>-<init>/<name>.json``; summary: ``reports/eval/multistart/region_descent.json``.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "experiments"))

from multistart_selection import LINES, SETS, samples  # noqa: E402

MASKS = REPO / "runs" / "multistart_selection"
OUT = REPO / "runs" / "region_descent"
SUMMARY = REPO / "reports" / "eval" / "multistart" / "region_descent.json"
PER_PAIR = SUMMARY.with_name("region_descent_per_pair.jsonl")
K = 20


class RegionCost:
    """Exact Dirichlet spectra of vertex regions of one (working) mesh against fixed targets."""

    def __init__(self, bundle, targets: dict, F: np.ndarray):
        from mmpartial.graph import adjacency

        self.b, self.targets = bundle, targets
        self.A = adjacency(F, bundle.W.shape[0])
        self.memo = {}
        self.n_evals = 0

    def interior(self, R: np.ndarray) -> np.ndarray:
        out = (self.A @ (~R).astype(np.float64)) > 0
        return R & ~out

    def __call__(self, R: np.ndarray) -> float:
        from mmpartial.spectra import generalized_eigs

        key = np.packbits(R).tobytes()
        if key in self.memo:
            return self.memo[key]
        free = self.interior(R)
        e = np.inf
        if free.sum() >= 3 * max(mu.size for mu in self.targets.values()):
            e = 0.0
            try:
                for m, mu in self.targets.items():
                    lam = generalized_eigs(self.b.W, self.b.metric_mass(m), mu.size, pinned=~free, tol=1e-6)[0]
                    e += float(np.mean(np.abs(lam - mu) / mu))
            except Exception:  # a degenerate region cannot be accepted
                e = np.inf
        self.n_evals += 1
        self.memo[key] = e
        return e


def segments(V: np.ndarray, idx: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    """(len(idx),) labels 0..n-1: k-means of the positions ``V[idx]``."""
    from scipy.cluster.vq import kmeans2

    if idx.size <= n:
        return np.arange(idx.size)
    _, lab = kmeans2(V[idx], n, seed=seed, minit="++")
    return lab


def descend(cost: RegionCost, V: np.ndarray, R: np.ndarray, segs=(6, 12, 24), max_moves: int = 60,
            max_seconds: float = 120.0):
    """Greedy best-improvement descent of ``cost`` over boundary-piece moves (see module)."""
    t0 = time.perf_counter()
    R = R.copy()
    e = cost(R)
    history = [e]
    level = 0
    while len(history) <= max_moves and time.perf_counter() - t0 < max_seconds:
        outside_ring = (~R) & ((cost.A @ R.astype(np.float64)) > 0)
        inside_ring = R & ((cost.A @ (~R).astype(np.float64)) > 0)
        ring = np.flatnonzero(outside_ring | inside_ring)
        lab = np.full(R.size, -1)
        lab[ring] = segments(V, ring, segs[level])
        best, best_R = e, None
        for s in range(segs[level]):
            piece = lab == s
            for cand in (R | (piece & outside_ring), R & ~(piece & inside_ring)):
                if np.array_equal(cand, R):
                    continue
                ec = cost(cand)
                if ec < best:
                    best, best_R = ec, cand
        if best_R is None:
            if level + 1 < len(segs):
                level += 1
                continue
            break
        R, e = best_R, best
        history.append(e)
    return R, history


def run(which: str, init: str, limit: int | None, n_work: int, k: int = K) -> None:
    from mmpartial.align import partial_targets, work_shape
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import normalize_pair
    from mmpartial.scores import iou

    recs = {r["name"]: r for r in map(json.loads, LINES.open()) if r["set"] == which}
    folder = OUT / (f"{which}-{init}" + ("" if k == K else f"-k{k}") + ("" if n_work == 1500 else f"-n{n_work}"))
    folder.mkdir(parents=True, exist_ok=True)
    for j, (name, partial, full, gt) in enumerate(samples(which)):
        if limit is not None and j >= limit:
            break
        path = folder / f"{name}.json"
        if path.exists() or name not in recs:
            continue
        t0 = time.perf_counter()
        rec = recs[name]
        masks = np.load(MASKS / which / f"{name}.npz")["masks"]
        ious = [s["iou"] for s in rec["starts"]]
        if init == "truth":
            masks, ious, i0 = np.asarray(gt, bool)[None], [1.0], 0
        else:
            i0 = int(np.argmax(ious)) if init == "oracle" else next(i for i, s in enumerate(rec["starts"]) if s["chosen"])
        p_n, f_n, _ = normalize_pair(partial, full)
        ws = work_shape(f_n, n_work)
        targets = partial_targets(p_n, {"lbo": k, "si": k}, ws, "density")[0]
        cost = RegionCost(ws.bundle, targets, ws.mesh.F)
        R0 = ws.mask_to_work(masks[i0])
        R, hist = descend(cost, ws.mesh.V, R0)
        out_mask = ws.values_to_full(R.astype(np.float64)) >= 0.5
        mass = lumped_mass(full.V, full.F)
        truth_cost = cost(ws.mask_to_work(np.asarray(gt, bool)))
        row = {"name": name, "init": init, "k": k, "n_work": n_work, "init_iou": ious[i0],
               "init_work_iou": iou(ws.values_to_full(R0.astype(np.float64)) >= 0.5, gt, mass),
               "iou": iou(out_mask, gt, mass), "cost0": hist[0], "cost": hist[-1], "truth_cost": truth_cost,
               "moves": len(hist) - 1, "evals": cost.n_evals, "seconds": time.perf_counter() - t0,
               "all_ones_iou": rec["all_ones_iou"]}
        path.write_text(json.dumps(row))
        print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v) for k, v in row.items()}), flush=True)


def summary() -> dict:
    out = {"command": "python experiments/region_descent.py run --set S --init I [--k K] [--n-work N]; "
                      "python experiments/region_descent.py summary",
           "records": str(PER_PAIR.relative_to(REPO)), "runs": {}}
    lines = []
    for folder in sorted(OUT.glob("*-*")):
        rows = [json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))]
        lines += [json.dumps({"run": folder.name, **r}) + "\n" for r in rows]
        if rows:
            out["runs"][folder.name] = {
                "n": len(rows), **{k: float(np.mean([r[k] for r in rows]))
                                   for k in ("init_iou", "init_work_iou", "iou", "all_ones_iou", "seconds")},
                "better_by_0.01": int(sum(r["iou"] > r["init_iou"] + 0.01 for r in rows)),
                "worse_by_0.01": int(sum(r["iou"] < r["init_iou"] - 0.01 for r in rows)),
                "truth_cheaper_than_result": int(sum(r["truth_cost"] < r["cost"] for r in rows)),
                "median_cost_over_truth_cost": float(np.median([r["cost"] / r["truth_cost"] for r in rows]))}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    PER_PAIR.write_text("".join(lines))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("command", choices=["run", "summary"])
    p.add_argument("--set", choices=SETS, default="validation")
    p.add_argument("--init", choices=["shot", "oracle", "truth"], default="shot")
    p.add_argument("--limit", type=int, default=None)
    p.add_argument("--n-work", type=int, default=1500)
    p.add_argument("--k", type=int, default=K, help="eigenvalues per metric")
    a = p.parse_args(argv)
    if a.command == "run":
        run(a.set, a.init, a.limit, a.n_work, a.k)
    else:
        print(json.dumps(summary(), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
