"""Choosing among the full multi-start's converged starts by boundary length (issue 13, item 3).

    python experiments/multistart_boundary.py --set validation     # -> reports/eval/multistart/boundary.json
    python experiments/multistart_boundary.py --set cuts           # only if the validation rule passed

The SHOT choice gains little from more starts (``multistart_coverage.py``): the full search lacks a
choice, and every rule tried so far scores the region by what a spectrum or a descriptor sees. A cut
has a second intrinsic invariant that the spectrum only sees indirectly: the length of its boundary.
The region where a partial lies on the full shape has (up to the mesh's staircase) the partial's
boundary length, whatever the pose; a region of the right area cut elsewhere (a leg instead of a
torso) has another. Per start: ``L`` the boundary length of its mask on the full shape (edges of the
faces with all three vertices in the mask that only one such face holds, the full shape's own
boundary left out), against the partial's boundary length ``L_p``; the score ``|log(L / (b L_p))|``:

* ``boundary``: b = 1;
* ``boundary_cal``: b the median over the *validation* pairs of ``L(truth) / L_p`` (the staircase of a
  vertex mask; ground truth of training-side pairs only, used on CUTS as a constant);

and their rank sums with ``shot`` and ``area`` (as :mod:`experiments.multistart_selection` defines them).
The masks are those ``multistart_selection.py run --out runs/multistart_selection`` keeps (``.npz``
per pair). The rule, written before any of these numbers: the best rule on validation is run on CUTS
only if it beats SHOT there by at least ``MIN_GAIN``.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.multistart_selection import samples  # noqa: E402

OUT = REPO / "reports" / "eval" / "multistart" / "boundary.json"
LINES = OUT.with_name("boundary_per_pair.jsonl")  # per pair: lengths, each start's IoU, each rule's choice
MASKS = REPO / "runs" / "multistart_selection"
MIN_GAIN = 0.03
RULES = (("boundary",), ("boundary_cal",), ("boundary", "area"), ("boundary_cal", "area"), ("boundary", "shot"),
         ("boundary_cal", "shot"), ("boundary_cal", "area", "shot"))


def _edges(F: np.ndarray) -> np.ndarray:
    """(3 m, 2) sorted vertex pairs of the faces' edges."""
    return np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)


def boundary_edges(F: np.ndarray) -> np.ndarray:
    """(b, 2) the edges that only one face of ``F`` holds."""
    e, counts = np.unique(_edges(F), axis=0, return_counts=True)
    return e[counts == 1]


def boundary_length(V: np.ndarray, F: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Length of the boundary of the faces with all three vertices in ``mask`` (all faces: None),
    without the edges that are on the boundary of the whole mesh ``F``."""
    own = {tuple(e) for e in boundary_edges(F)}
    keep = F if mask is None else F[mask[F].all(axis=1)]
    if len(keep) == 0:
        return 0.0
    b = boundary_edges(keep)
    if mask is not None and own:
        b = np.array([e for e in b if tuple(e) not in own]).reshape(-1, 2)
    return float(np.linalg.norm(V[b[:, 0]] - V[b[:, 1]], axis=1).sum())


def pair_lengths(which: str):
    """{name: (record, L_p, L_truth, [L per start])} for the pairs whose masks were kept."""
    out = {}
    for name, partial, full, gt in samples(which):
        path = MASKS / which / f"{name}.json"
        if not path.exists():
            continue
        rec = json.loads(path.read_text())
        masks = np.load(path.with_suffix(".npz"))["masks"]
        L = [boundary_length(full.V, full.F, m) for m in masks]
        out[name] = (rec, boundary_length(partial.V, partial.F), boundary_length(full.V, full.F, gt), L)
        print(which, name, f"L_p {out[name][1]:.3f}, L_truth {out[name][2]:.3f}", flush=True)
    return out


def choose(rec: dict, L: list, L_p: float, b: float, rule: tuple) -> int:
    st = rec["starts"]
    sc = {"shot": np.array([s["shot"] for s in st]),
          "area": np.array([abs(s["area_fraction"] - rec["partial_area_fraction"]) for s in st])}
    sc["boundary"] = np.abs(np.log(np.maximum(L, 1e-12) / L_p))
    sc["boundary_cal"] = np.abs(np.log(np.maximum(L, 1e-12) / (b * L_p)))
    ranks = sum(np.argsort(np.argsort(sc[c], kind="stable"), kind="stable") for c in rule)
    return int(np.argmin(ranks))


def evaluate(pairs: dict, b: float) -> dict:
    res = {"n": len(pairs), "shot": float(np.mean([next(s["iou"] for s in r["starts"] if s["chosen"])
                                                   for r, *_ in pairs.values()])),
           "oracle": float(np.mean([max(s["iou"] for s in r["starts"]) for r, *_ in pairs.values()])),
           "all_ones": float(np.mean([r["all_ones_iou"] for r, *_ in pairs.values()])), "rules": {}}
    for rule in RULES:
        res["rules"]["+".join(rule)] = float(np.mean([r["starts"][choose(r, L, L_p, b, rule)]["iou"]
                                                      for r, L_p, _, L in pairs.values()]))
    # how well the boundary length tracks quality across a pair's starts (Spearman, median over pairs)
    from scipy.stats import spearmanr

    rho = [spearmanr(np.abs(np.log(np.maximum(L, 1e-12) / (b * L_p))), [s["iou"] for s in r["starts"]])[0]
           for r, L_p, _, L in pairs.values()]
    res["median_spearman_boundary_cal_vs_iou"] = float(np.nanmedian(rho))
    return res


def per_pair_lines(which: str, pairs: dict, b: float) -> list[str]:
    out = []
    for name, (rec, L_p, L_t, L) in pairs.items():
        out.append(json.dumps({"set": which, "name": name, "partial_boundary": L_p, "truth_boundary": L_t,
                               "start_boundary": L, "start_iou": [s["iou"] for s in rec["starts"]],
                               "chosen": {"+".join(r): choose(rec, L, L_p, b, r) for r in RULES}}))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--set", choices=["validation", "cuts"], default="validation")
    a = p.parse_args(argv)
    out = json.loads(OUT.read_text()) if OUT.exists() else {}
    out["command"] = "python experiments/multistart_boundary.py --set validation [then --set cuts]"
    if a.set == "validation":
        val = pair_lengths("validation")
        ratios = [Lt / Lp for _, Lp, Lt, _ in val.values() if Lp > 0]
        b = float(np.median(ratios))
        out["b"] = b
        LINES.write_text("".join(line + "\n" for line in per_pair_lines("validation", val, b)))
        out["b_made_on"] = "median L(truth) / L_partial over the nested validation pairs"
        out["validation"] = evaluate(val, b)
        best = max(out["validation"]["rules"], key=out["validation"]["rules"].get)
        out["rule"] = f"the best rule on validation goes to CUTS only if it beats SHOT there by at least {MIN_GAIN}"
        out["best_rule"] = best
        out["passed"] = out["validation"]["rules"][best] >= out["validation"]["shot"] + MIN_GAIN
        out.pop("cuts", None)
    else:
        if not out.get("passed"):
            raise SystemExit("the validation rule did not pass: no CUTS run")
        cuts = pair_lengths("cuts")
        out["cuts"] = evaluate(cuts, out["b"])
        keep = [line for line in LINES.read_text().splitlines() if json.loads(line)["set"] != "cuts"]
        LINES.write_text("".join(line + "\n" for line in keep + per_pair_lines("cuts", cuts, out["b"])))
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
