"""Region proposals filtered by their boundary: loop count and length beside the dual-spectra cost
(issue 13, item 3: the axiomatic multi-start at 0.70 on CUTS).

    python experiments/proposals_boundary.py run --set validation|poses [--shard i/n]   # resumable
    python experiments/proposals_boundary.py summary   # -> reports/eval/multistart/proposals_boundary.json

Why. The first 20 Dirichlet eigenvalues of a region say little about its boundary; the heat-trace
expansion ``Z(t) ~ A / (4 pi t) - L / (8 sqrt(pi t)) + chi / 6`` puts the boundary length L and the
Euler characteristic chi (for a genus-0 piece, 2 minus its number of boundary loops) in the high
frequencies the cost does not reach. Both are isometry invariants: a partial and its true region
have the same number of boundary loops and (up to the cut's meshing) the same boundary length,
while a wrong candidate of the same area (a limb instead of a half body, a half body cut through
the legs) need not. The signature study before this one (``proposals_metric.py``: distances within
the region) missed its bar.

Per candidate (the session-10 proposals, unrefined), on the refiner's working shape: the faces with
all three vertices in the region; its boundary edges (edges of exactly one such face) split into
loops (connected components); ``loops``: the loops at least 10 % of the partial's total boundary
length long (shorter ones are discretisation: level sets and balls on a coarse mesh leave small
islands); ``blen``: total boundary length / the partial's. The partial's own, the same on its
working mesh.

Rules (unrefined, fixed before any number of this script was computed): ``cost`` (the cheapest
candidate); ``loops`` (the cheapest among the candidates with the partial's loop count, else the
cheapest); ``blen@20`` (of the 20 cheapest, the one with ``blen`` nearest 1); ``loops+blen@20``
(among the 20 cheapest with the partial's loop count, ``blen`` nearest 1; else ``blen@20``).
Bar, as for the signature study: a rule goes on to a refined stage only if it beats ``cost`` by at
least +0.03 over the 64 pairs together and is not below ``cost`` on either set. Sets: as in
``proposals_metric.py`` (the 32 nested validation cuts; 32 fresh TOSCA pose cuts, seed 2600).
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.proposals_metric import SETS, ranked_proposals, samples  # noqa: E402
from experiments.records import done, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "multistart"
LINES = OUT / "proposals_boundary_per_pair.jsonl"
SUMMARY = OUT / "proposals_boundary.json"
MIN_LOOP = 0.10
TOP = 20
BAR = 0.03


def boundary_loops(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(b,) lengths of the boundary loops of the triangle set ``F`` (m, 3) on vertices ``V``: the
    connected components of the edges that belong to exactly one face (mesh units)."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    u, count = np.unique(e, axis=0, return_counts=True)
    b = u[count == 1]
    if len(b) == 0:
        return np.zeros(0)
    n = V.shape[0]
    G = sp.coo_matrix((np.ones(len(b)), (b[:, 0], b[:, 1])), shape=(n, n))
    _, lab = connected_components(G, directed=False)
    lengths = np.linalg.norm(V[b[:, 0]] - V[b[:, 1]], axis=1)
    return np.bincount(lab[b[:, 0]], weights=lengths)[np.unique(lab[b[:, 0]])]


def region_faces(F: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The faces of ``F`` (m, 3) with all three vertices in ``mask`` (n,) bool."""
    return F[mask[F].all(axis=1)]


def describe(loops: np.ndarray, ref_length: float) -> dict:
    """{"loops": loops at least MIN_LOOP x ``ref_length`` long, "blen": total length / ``ref_length``}."""
    return {"loops": int((loops >= MIN_LOOP * ref_length).sum()), "blen": float(loops.sum() / ref_length)}


def run_pair(name, partial, full, gt) -> dict:
    from mmpartial.scores import iou, trivial_baselines

    t0 = time.perf_counter()
    r, props, mass, t_prop = ranked_proposals(partial, full)
    pw, wm = r.partial_work, r.work.mesh
    lp = boundary_loops(pw.V, pw.F)
    ref = float(lp.sum())
    own = describe(lp, ref)
    cands = []
    for p in props:
        full_mask = r.work.values_to_full(p.work_mask.astype(np.float64)) >= 0.5
        cands.append({"c": p.name, "cost": p.cost, "iou": iou(full_mask, gt, mass),
                      **describe(boundary_loops(wm.V, region_faces(wm.F, p.work_mask)), ref)})
    base = trivial_baselines(gt, mass=mass, F=full.F, V=full.V)
    gt_work = r.work.mask_to_work(gt)
    return {"name": name, "all_ones": base["all_ones_iou"], "random_region": base["random_region_iou"],
            "partial": own, "truth": describe(boundary_loops(wm.V, region_faces(wm.F, gt_work)), ref),
            "proposal_seconds": t_prop, "seconds": time.perf_counter() - t0, "candidates": cands}


def run(which: str, spec: str) -> None:
    LINES.parent.mkdir(parents=True, exist_ok=True)
    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for name, partial, full, gt in pending(samples(which), spec, finished, lambda t: (which, t[0])):
            rec = {"set": which, **run_pair(name, partial, full, gt)}
            print(json.dumps(rec), file=f, flush=True)
            print(f"{which} {name}: partial {rec['partial']}, truth {rec['truth']}, cost pick "
                  f"{rec['candidates'][0]['iou']:.3f} ({rec['candidates'][0]['loops']} loops), "
                  f"loops pick {rule_iou(rec, 'loops'):.3f}", flush=True)


def rule_iou(rec: dict, rule: str) -> float:
    """The IoU of ``rule``'s unrefined choice on one pair record (module docstring)."""
    c, n = rec["candidates"], rec["partial"]["loops"]  # cheapest first
    same = [x for x in c if x["loops"] == n]
    if rule == "cost":
        return c[0]["iou"]
    if rule == "oracle":
        return max(x["iou"] for x in c)
    if rule == "loops":
        return (same or c)[0]["iou"]
    near = lambda xs: min(xs, key=lambda x: abs(x["blen"] - 1.0))["iou"]  # noqa: E731
    if rule == f"blen@{TOP}":
        return near(c[:TOP])
    if rule == f"loops+blen@{TOP}":
        top = [x for x in c[:TOP] if x["loops"] == n]
        return near(top or c[:TOP])
    raise ValueError(rule)


RULES = ["cost", "loops", f"blen@{TOP}", f"loops+blen@{TOP}"]


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/proposals_boundary.py run --set validation && python "
                      "experiments/proposals_boundary.py run --set poses && python experiments/proposals_boundary.py summary",
           "bar": BAR, "sets": {}}
    for s in SETS:
        sel = [r for r in rows if r["set"] == s]
        if sel:
            out["sets"][s] = {
                "n": len(sel), "all_ones": float(np.mean([r["all_ones"] for r in sel])),
                "random_region": float(np.mean([r["random_region"] for r in sel])),
                "oracle": float(np.mean([rule_iou(r, "oracle") for r in sel])),
                "rules": {k: float(np.mean([rule_iou(r, k) for r in sel])) for k in RULES},
                "truth_has_partials_loops": int(sum(r["truth"]["loops"] == r["partial"]["loops"] for r in sel)),
                "truth_blen_median": float(np.median([r["truth"]["blen"] for r in sel]))}
    out["all"] = {k: float(np.mean([rule_iou(r, k) for r in rows])) for k in RULES}
    if all(s in out["sets"] and out["sets"][s]["n"] >= 32 for s in SETS):
        best = max(RULES[1:], key=lambda k: out["all"][k])
        ok = (out["all"][best] >= out["all"]["cost"] + BAR
              and all(out["sets"][s]["rules"][best] >= out["sets"][s]["rules"]["cost"] for s in SETS))
        out["verdict"] = {"best_rule": best, "iou": out["all"][best], "passes": bool(ok)}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
