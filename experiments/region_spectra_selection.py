"""Choosing the multi-start's region by the spectra of the region itself (issue 13, item 3).

    python experiments/region_spectra_selection.py run --set validation --shard 0/2   # resumable
    python experiments/region_spectra_selection.py run --set cuts --shard 1/2
    python experiments/region_spectra_selection.py summary    # -> reports/eval/multistart/region_spectra.json

The full 41-start search (``experiments/multistart_selection.py``) reaches a start better than the
chosen one on most shapes (CUTS: oracle 0.737 against SHOT's 0.597), so the choice among the
converged starts costs 0.14. Every criterion measured there judges a start through the optimiser's
own model: a soft potential of finite height (``cost``, ``mask_cost``) or SHOT histograms projected
on the full shape's eigenfunctions (``shot``). Here each start's binary region is cut out of the
full shape as a mesh of its own (the faces whose three vertices are in the mask, largest connected
piece) and its *exact* Dirichlet LBO and SI-LBO eigenvalues (k = 20 each, the alignment's targets)
are compared with the partial's: ``region_spectra`` = mean relative eigenvalue error, LBO + SI.
This is the paper's cost without the potential's leakage and without the working resolution.

Reads the per-start masks of ``runs/multistart_selection/<set>/<name>.npz`` and the per-pair
records (no optimisation is repeated); writes one JSON per pair to ``runs/region_spectra/<set>/``.
The rule is chosen on ``validation`` (the nested validation pairs, engine plane cuts of the SHREC'16
null shapes; no CUTS partial) and only reported on ``cuts``. Every IoU stands beside the all-ones
mask and the recorded SHOT choice on the same pairs.
"""
from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "experiments"))

from multistart_selection import CRITERIA, LINES, SETS, choose_on_validation, samples  # noqa: E402
from multistart_selection import scores as recorded_scores  # noqa: E402

MASKS = REPO / "runs" / "multistart_selection"
OUT = REPO / "runs" / "region_spectra"
SUMMARY = REPO / "reports" / "eval" / "multistart" / "region_spectra.json"
PER_PAIR = SUMMARY.with_name("region_spectra_per_pair.jsonl")  # per pair: every start's errors and the truth's
K = 20
NEW = ("region_spectra", "region_lbo", "region_si")


def region_mesh(full, mask: np.ndarray):
    """The largest edge-connected piece of the faces of ``full`` with all three vertices in ``mask``
    (n,) bool, as a compact Mesh; None if it has fewer than 3 faces."""
    import scipy.sparse as sp

    from mmpartial.graph import components
    from mmpartial.mesh import Mesh

    F = full.F[mask[full.F].all(axis=1)]
    if len(F) < 3:
        return None
    n = full.V.shape[0]
    i, j = np.concatenate([F[:, 0], F[:, 1], F[:, 2]]), np.concatenate([F[:, 1], F[:, 2], F[:, 0]])
    A = sp.coo_matrix((np.ones(i.size), (i, j)), shape=(n, n)).tocsr()
    used = np.zeros(n, bool)
    used[F.ravel()] = True
    lab = components(A, keep=used)
    big = np.bincount(lab[used]).argmax()
    F = F[lab[F[:, 0]] == big]
    keep = np.unique(F)
    remap = np.full(n, -1)
    remap[keep] = np.arange(keep.size)
    return Mesh.from_arrays(full.V[keep], remap[F], name="region", quiet=True)


def relative_error(evals: np.ndarray, target: np.ndarray) -> float:
    return float(np.mean(np.abs(evals - target) / target))


def pair_scores(partial, full, masks: np.ndarray) -> list[dict]:
    """Per start: relative Dirichlet eigenvalue errors of its region against the partial."""
    from mmpartial.descriptors import spectra

    tp = spectra(partial, K, bc="dirichlet")
    seen, rows = {}, []
    for m in masks:
        key = np.packbits(m).tobytes()
        if key not in seen:
            mesh = region_mesh(full, m)
            if mesh is None or mesh.n_vertices < 3 * K:
                seen[key] = {"region_lbo": np.inf, "region_si": np.inf}
            else:
                try:
                    lbo, si = spectra(mesh, K, bc="dirichlet")
                    seen[key] = {"region_lbo": relative_error(lbo, tp[0]), "region_si": relative_error(si, tp[1])}
                except Exception as exc:  # a degenerate region: the start cannot be chosen
                    seen[key] = {"region_lbo": np.inf, "region_si": np.inf, "error": str(exc)[:200]}
        r = dict(seen[key])
        r["region_spectra"] = r["region_lbo"] + r["region_si"]
        rows.append(r)
    return rows


def run(which: str, shard: str) -> None:
    from mmpartial.pipeline import normalize_pair

    i, n = (int(x) for x in shard.split("/"))
    folder = OUT / which
    folder.mkdir(parents=True, exist_ok=True)
    for j, (name, partial, full, gt) in enumerate(samples(which)):
        path, masks = folder / f"{name}.json", MASKS / which / f"{name}.npz"
        if j % n != i or path.exists() or not masks.is_file():
            continue
        t0 = time.perf_counter()
        p_n, f_n, _ = normalize_pair(partial, full)
        rows = pair_scores(p_n, f_n, np.load(masks)["masks"])
        truth = pair_scores(p_n, f_n, np.asarray(gt, bool)[None])[0]  # evaluation only: never chooses
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps({"name": name, "seconds": time.perf_counter() - t0, "starts": rows, "truth": truth}))
        tmp.replace(path)
        print(which, name, f"{time.perf_counter() - t0:.1f}s", flush=True)


def _records(which: str) -> list[dict]:
    recs = {r["name"]: r for r in map(json.loads, LINES.open()) if r["set"] == which}
    out = []
    for p in sorted((OUT / which).glob("*.json")):
        extra = json.loads(p.read_text())
        rec = recs[extra["name"]]
        for st, e in zip(rec["starts"], extra["starts"]):
            st.update(e)
        rec["truth_region_spectra"] = extra["truth"]["region_spectra"]
        out.append(rec)
    return out


def _scores(rec: dict) -> dict:
    sc = recorded_scores(rec)
    for c in NEW:
        sc[c] = np.array([s[c] for s in rec["starts"]])
    return sc


def rules() -> list[tuple[str, ...]]:
    """Each new criterion alone and in rank sums with one or two recorded ones."""
    out = [(c,) for c in NEW]
    for c in NEW:
        out += [(c, a) for a in CRITERIA] + [(c, a, b) for a, b in itertools.combinations(CRITERIA, 2)]
    return out + [("shot",)]


def pick(sc: dict, rule) -> int:
    ranks = sum(np.argsort(np.argsort(sc[c], kind="stable"), kind="stable") for c in rule)
    return int(np.argmin(ranks))


def evaluate(recs: list[dict]) -> dict:
    res = {"n": len(recs), "all_ones_iou": float(np.mean([r["all_ones_iou"] for r in recs])),
           "oracle_iou": float(np.mean([max(s["iou"] for s in r["starts"]) for r in recs])),
           "recorded_shot_choice_iou": float(np.mean([next(s["iou"] for s in r["starts"] if s["chosen"])
                                                      for r in recs])),
           "rules": {}}
    scs = [_scores(r) for r in recs]
    res["median_truth_region_spectra"] = float(np.median([r["truth_region_spectra"] for r in recs]))
    res["median_lowest_start_region_spectra"] = float(np.median([sc["region_spectra"].min() for sc in scs]))
    res["truth_cheaper_than_every_start"] = int(sum(r["truth_region_spectra"] < sc["region_spectra"].min()
                                                    for r, sc in zip(recs, scs)))
    for rule in rules():
        res["rules"]["+".join(rule)] = float(np.mean([r["starts"][pick(sc, rule)]["iou"] for r, sc in zip(recs, scs)]))
    # is the truth's region cheaper? Spearman of region_spectra against IoU, per pair, then the median
    rho = []
    for r, sc in zip(recs, scs):
        ok = np.isfinite(sc["region_spectra"])
        if ok.sum() > 3:
            a = np.argsort(np.argsort(sc["region_spectra"][ok]))
            b = np.argsort(np.argsort(-np.array([s["iou"] for s in r["starts"]])[ok]))
            rho.append(float(np.corrcoef(a, b)[0, 1]))
    res["median_spearman_region_spectra_vs_iou_rank"] = float(np.median(rho)) if rho else None
    return res


def summary() -> dict:
    out = {"command": "python experiments/region_spectra_selection.py run --set {validation,cuts} --shard i/2; "
                      "python experiments/region_spectra_selection.py summary",
           "k": K, "records": str(PER_PAIR.relative_to(REPO)) + " (with " + str(LINES.relative_to(REPO)) + ")",
           "sets": {}}
    lines = []
    for which in SETS:
        for p in sorted((OUT / which).glob("*.json")):
            lines.append(json.dumps({"set": which, **json.loads(p.read_text())}) + "\n")
    PER_PAIR.write_text("".join(lines))
    for which in SETS:
        recs = _records(which)
        if recs:
            out["sets"][which] = evaluate(recs)
    choose_on_validation(out)
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("command", choices=["run", "summary"])
    p.add_argument("--set", choices=SETS, default="validation")
    p.add_argument("--shard", default="0/1")
    a = p.parse_args(argv)
    if a.command == "run":
        run(a.set, a.shard)
    else:
        print(json.dumps(summary(), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
