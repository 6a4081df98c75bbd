"""Region proposals re-ranked by an intrinsic distance signature beside the dual-spectra cost (issue 13,
item 3: the axiomatic multi-start at 0.70 on CUTS).

    python experiments/proposals_metric.py run --set validation|poses [--shard i/n]   # resumable
    python experiments/proposals_metric.py summary   # -> reports/eval/multistart/proposals_metric.json

Why. The region proposals (``mmpartial/proposals.py``, the default axiomatic search) contain a region
of IoU 0.81 on average on CUTS, but the dual-spectra cost picks one of 0.64-0.66: among regions of
the same area the Dirichlet spectra differ too little (a sharper cost did not help,
``proposals_sharp.json``). A second, independent isometry invariant of a region is its metric: the
distribution of geodesic distances within it. A partial and its true region are (nearly) isometric,
so their distance distributions agree; the front and the rear half of a quadruped, or a leg and an
arm of the same area, need not.

Signature (:func:`signature`): on a mesh piece (vertex subset, edge graph with Euclidean lengths,
vertex areas), edge-path distances from 48 source vertices drawn by area (seed 0) to every vertex;
``dist``: the area-weighted quantiles (5 %, 10 %, ..., 95 %) of those distances; ``ecc``: the
quantiles of each source's area-weighted mean distance. The partial is taken at the refiner's working
resolution (its vertex density equals the working full shape's, so edge paths are distorted alike).
Signature distances (:func:`sig_distances`): ``abs``: mean |q_partial - q_region| / mean q_partial
over the ``dist`` quantiles; ``rel``: the same after dividing each by its own mean (shape of the
distribution only); ``ecc``: ``abs`` on the ``ecc`` quantiles.

Sets (training side only; nothing trained is involved, but CUTS is the test):

* ``validation``: the 32 nested validation pairs (engine plane cuts of the SHREC'16 null shapes, in
  their own pose; the set that chose the proposal rule in session 10);
* ``poses``: 32 fresh engine plane cuts of real TOSCA poses against another pose of the same subject
  (4 per subject, seed 2600, noise-free, as CUTS's partials are cuts of other poses); drawn for this
  study, never used before.

Stage 1 (this script's ``run``): per pair, every proposal's dual cost, IoU (evaluation only) and
three signature distances; no refinement. Rules evaluated (``summary``), all unrefined:
``cost`` (the cheapest candidate; CUTS 0.661 in session 10), ``sig:<v>`` (smallest signature distance
v), ``rank:<v>`` (smallest sum of the two ranks), ``rank@20:<v>`` (the 20 cheapest by cost, then the
smallest signature distance v). Decision rule, fixed before any signature number was computed: a
variant goes on to a refined stage (stage 2, its own rule written before it runs) only if its best
unrefined rule beats ``cost`` by at least +0.03 on the 64 pairs together and is not below ``cost``
on either set.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

from experiments.records import done, pending, run_summary_main  # noqa: E402

SETS = ("validation", "poses")
OUT = REPO / "reports" / "eval" / "multistart"
LINES = OUT / "proposals_metric_per_pair.jsonl"
SUMMARY = OUT / "proposals_metric.json"
QUANTILES = np.linspace(0.05, 0.95, 19)
N_SOURCES = 48
VARIANTS = ("abs", "rel", "ecc")
TOP = 20
BAR = 0.03


def samples(which):
    if which == "validation":
        from experiments.multistart_selection import samples as ms_samples

        yield from ms_samples("validation")
        return
    from validate import SETTINGS

    from mmpartial.cache import OperatorCache
    from mmpartial.data.partiality import PartialitySettings
    from mmpartial.data.sources import engine_pairs, load_subjects

    st = PartialitySettings.from_dict({**SETTINGS, "noise": 0.0})
    real = load_subjects(REPO.parent / "shared" / "data" / "tosca" / "tosca_hires_76.tar.xz", None, 6000,
                         OperatorCache())
    for s in engine_pairs(real, 4, 2600, kinds=("cut",), settings=st, null_share=0.0):
        yield s.name, s.partial, s.full, s.gt_full


def weighted_quantiles(x: np.ndarray, w: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Quantiles ``q`` of the values ``x`` (m,) with weights ``w`` (m,)."""
    o = np.argsort(x)
    c = np.cumsum(w[o])
    return np.interp(q * c[-1], c, x[o])


def signature(G, mass: np.ndarray, keep: np.ndarray | None = None, seed: int = 0) -> dict:
    """{"dist": (19,), "ecc": (19,)} of the piece ``keep`` (n,) bool of the graph ``G`` (n, n) with
    vertex areas ``mass`` (n,) (module docstring); mesh units."""
    from scipy.sparse.csgraph import dijkstra

    idx = np.arange(G.shape[0]) if keep is None else np.flatnonzero(keep)
    H, m = G[idx][:, idx], mass[idx]
    rng = np.random.default_rng(seed)
    src = rng.choice(len(idx), size=min(N_SOURCES, len(idx)), replace=False, p=m / m.sum())
    D = dijkstra(H, directed=False, indices=src)
    ok = np.isfinite(D)
    W = np.broadcast_to(m, D.shape)
    dist = weighted_quantiles(D[ok], W[ok], QUANTILES)
    ecc = np.array([(d[o] * m[o]).sum() / m[o].sum() for d, o in zip(D, ok)])
    return {"dist": dist, "ecc": weighted_quantiles(ecc, np.ones_like(ecc), QUANTILES)}


def sig_distances(sp: dict, sr: dict) -> dict:
    """{variant: distance} between the partial's signature ``sp`` and a region's ``sr``."""
    a, b = sp["dist"], sr["dist"]
    return {"abs": float(np.abs(a - b).mean() / a.mean()),
            "rel": float(np.abs(a / a.mean() - b / b.mean()).mean()),
            "ecc": float(np.abs(sp["ecc"] - sr["ecc"]).mean() / sp["ecc"].mean())}


def ranked_proposals(partial, full):
    """(refiner, proposals cheapest first, vertex areas (n_full,) of the full shape, seconds) of one pair:
    the session-10 proposals (:func:`mmpartial.proposals.proposals`) on the pair normalised to a
    unit-area full shape, the refiner's defaults in mode "dual"."""
    from mmpartial.align import RefineConfig, Refiner
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import normalize_pair
    from mmpartial.proposals import proposals

    mass = lumped_mass(full.V, full.F)
    p_n, f_n, _ = normalize_pair(partial, full)
    t0 = time.perf_counter()
    r = Refiner(p_n, f_n, RefineConfig(mode="dual"))
    props = proposals(r)
    return r, props, mass, time.perf_counter() - t0


def run_pair(name, partial, full, gt) -> dict:
    from mmpartial.graph import edge_graph
    from mmpartial.scores import iou, trivial_baselines

    r, props, mass, t_prop = ranked_proposals(partial, full)
    pw = r.partial_work
    s_p = signature(edge_graph(pw.V, pw.F), np.asarray(r.partial_bundle.mass))
    wm = r.work.mesh
    G, m_work = edge_graph(wm.V, wm.F), np.asarray(r.work.bundle.mass)
    t1 = time.perf_counter()
    cands = []
    for p in props:
        full_mask = r.work.values_to_full(p.work_mask.astype(np.float64)) >= 0.5
        cands.append({"c": p.name, "cost": p.cost, "iou": iou(full_mask, gt, mass),
                      **sig_distances(s_p, signature(G, m_work, p.work_mask))})
    base = trivial_baselines(gt, mass=mass, F=full.F, V=full.V)
    return {"name": name, "all_ones": base["all_ones_iou"], "random_region": base["random_region_iou"],
            "proposal_seconds": t_prop, "signature_seconds": time.perf_counter() - t1, "candidates": cands}


def run(which: str, spec: str) -> None:
    LINES.parent.mkdir(parents=True, exist_ok=True)
    finished = done(LINES, "set", "name")
    with LINES.open("a") as f:
        for name, partial, full, gt in pending(samples(which), spec, finished, lambda t: (which, t[0])):
            rec = {"set": which, **run_pair(name, partial, full, gt)}
            print(json.dumps(rec), file=f, flush=True)
            c = rec["candidates"]
            by_abs = min(c, key=lambda x: x["abs"])
            print(f"{which} {name}: cost pick {c[0]['iou']:.3f}, abs pick {by_abs['iou']:.3f}, "
                  f"best {max(x['iou'] for x in c):.3f}, {rec['signature_seconds']:.1f} s", flush=True)


def rule_iou(rec: dict, rule: str) -> float:
    """The IoU of ``rule``'s unrefined choice on one pair record (module docstring)."""
    c = rec["candidates"]  # cheapest first
    if rule == "cost":
        return c[0]["iou"]
    if rule == "oracle":
        return max(x["iou"] for x in c)
    kind, v = rule.split(":")
    if kind == "sig":
        return min(c, key=lambda x: x[v])["iou"]
    if kind == "rank":
        rs = np.argsort(np.argsort([x[v] for x in c]))
        return c[int(np.argmin(np.arange(len(c)) + rs))]["iou"]
    if kind == f"rank@{TOP}":
        return min(c[:TOP], key=lambda x: x[v])["iou"]
    raise ValueError(rule)


RULES = ["cost"] + [f"{k}:{v}" for v in VARIANTS for k in ("sig", "rank", f"rank@{TOP}")]


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/proposals_metric.py run --set validation && python "
                      "experiments/proposals_metric.py run --set poses && python experiments/proposals_metric.py summary",
           "bar": BAR, "sets": {}}
    for s in SETS:
        sel = [r for r in rows if r["set"] == s]
        if sel:
            out["sets"][s] = {"n": len(sel), "all_ones": float(np.mean([r["all_ones"] for r in sel])),
                              "random_region": float(np.mean([r["random_region"] for r in sel])),
                              "oracle": float(np.mean([rule_iou(r, "oracle") for r in sel])),
                              "rules": {k: float(np.mean([rule_iou(r, k) for r in sel])) for k in RULES},
                              "median_signature_seconds": float(np.median([r["signature_seconds"] for r in sel]))}
    out["all"] = {k: float(np.mean([rule_iou(r, k) for r in rows])) for k in RULES}
    if all(s in out["sets"] and out["sets"][s]["n"] >= 32 for s in SETS):
        verdict = {}
        for v in VARIANTS:
            best = max((k for k in RULES if k.endswith(":" + v)), key=lambda k: out["all"][k])
            ok = (out["all"][best] >= out["all"]["cost"] + BAR
                  and all(out["sets"][s]["rules"][best] >= out["sets"][s]["rules"]["cost"] for s in SETS))
            verdict[v] = {"best_rule": best, "iou": out["all"][best], "passes": bool(ok)}
        out["verdict"] = verdict
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
