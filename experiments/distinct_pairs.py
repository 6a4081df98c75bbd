"""The session-11/12 view-step choices re-made on the distinct validation pairs

    python experiments/distinct_pairs.py      # -> reports/eval/nested/distinct_pairs.json

The "104 procedural and noisy validation pairs" (``experiments/pair_sets.py``) hold 24 pairs twice:
24 of the 56 ``noisy`` pairs are the very pairs of the ``procedural`` set (same name, same meshes:
the same fit scores in ``scan_views_per_pair.jsonl``), so three choices rest on 80 distinct pairs
weighted unevenly. This script drops those 24 from the ``noisy`` records and re-applies each choice's
own rule, as written in its script, to the 80 distinct pairs (no new run; the records are the
committed ones):

* ``experiments/scan_views.py``: the share threshold and region (best mean of the grid; rule +0.02
  over the pipeline before it, +0.10 on scans, clean nested cuts >= -0.005);
* ``experiments/rigid_gate.py choose``: tau, the decile of the fit scores with the best gated mean
  (its adoption was on 80 fresh pairs, untouched by the duplication). Rule, written after seeing the
  distinct pairs' choice (0.0723 against the shipped 0.0665) and before its adoption-pair numbers:
  the shipped tau stays unless the new one is >= 0.01 better on those 80 adoption pairs (a change
  of a confirmed default needs a confirmation of its own);
* ``experiments/view_density.py``: the densified copies (no full-resolution pair below the minimums,
  more decisions agreeing with full resolution than the plain fit, at most 5 placed that full
  resolution does not place);
* ``experiments/network_density.py`` (not adopted there, the closest call among the studies on these
  pairs): resampling, +0.01 at 10 % and >= -0.005 at full resolution.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.scan_views import REGIONS, SHARES, combined  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
SUMMARY = OUT / "distinct_pairs.json"


def load(stem: str) -> list[dict]:
    return [json.loads(line) for line in (OUT / f"{stem}_per_pair.jsonl").open()]


def distinct(rows: list[dict]) -> list[dict]:
    """``rows`` without the ``noisy`` records of pairs that are also in the ``procedural`` set."""
    twice = {r["name"] for r in rows if r["set"] == "procedural"}
    return [r for r in rows if not (r["set"] == "noisy" and r["name"] in twice)]


def scan_views(rows: list[dict]) -> dict:
    choose = [r for r in rows if r["set"] in ("procedural", "noisy")]
    clean = [r for r in rows if r["set"] == "clean"]
    scans = [r for r in choose if r["kind"] == "scan"]
    grid = {f"{reg}@{s}": float(np.mean(combined(choose, s, reg))) for s in SHARES for reg in REGIONS}
    best = max(grid, key=grid.get)
    reg, s = best.split("@")[0], float(best.split("@")[1])
    base = float(np.mean([r["default"] for r in choose]))
    scan, scan_base = float(np.mean(combined(scans, s, reg))), float(np.mean([r["default"] for r in scans]))
    cl, cl_base = float(np.mean(combined(clean, s, reg))), float(np.mean([r["default"] for r in clean]))
    return {"n": len(choose), "n_scans": len(scans), "grid": grid, "chosen": best, "before": base,
            "scans": scan, "scans_before": scan_base, "clean": cl, "clean_before": cl_base,
            "passed": grid[best] >= base + 0.02 and scan >= scan_base + 0.10 and cl >= cl_base - 0.005}


def rigid_gate(scan_rows: list[dict]) -> dict:
    from experiments.rigid_gate import SHARE

    sv = {(r["set"], r["name"]): r for r in scan_rows}
    rows = []
    for r in load("rigid_zoomout"):
        s = sv.get((r["set"], r["name"]))
        if s is not None and r["set"] in ("procedural", "noisy"):
            rows.append({"score": s["score"], "rigid": r["rigid"],
                         "current": s["view"] if s["share"] >= SHARE else s["default"]})
    scores = np.array([r["score"] for r in rows])
    grid = [float(np.quantile(scores, q)) for q in np.arange(1, 11) / 10]
    means = [float(np.mean([r["rigid"] if r["score"] <= t else r["current"] for r in rows])) for t in grid]
    best = int(np.argmax(means))
    shipped = json.loads((OUT / "rigid_gate_choice.json").read_text())["tau"]
    out = {"n": len(rows), "grid": grid, "means": means, "tau": grid[best], "gated": means[best],
           "current": float(np.mean([r["current"] for r in rows])), "shipped_tau": shipped,
           "shipped_tau_gated": float(np.mean([r["rigid"] if r["score"] <= shipped else r["current"] for r in rows]))}
    # the 80 fresh adoption pairs of rigid_gate.py (untouched by the duplication), at both taus
    scores = {(r["set"], r["name"]): r["score"] for r in load("rigid_gate")}
    fresh = [r for r in load("rigid_region") if (r["set"], r["name"]) in scores]
    for name, t in (("adoption_pairs_shipped_tau", shipped), ("adoption_pairs_distinct_tau", grid[best])):
        out[name] = {"n": len(fresh), "gated": float(np.mean([r["rigid"] if scores[(r["set"], r["name"])] <= t
                                                               else r["current"] for r in fresh]))}
    out["keep_shipped_tau"] = (out["adoption_pairs_distinct_tau"]["gated"]
                               < out["adoption_pairs_shipped_tau"]["gated"] + 0.01)
    return out


def view_density(rows: list[dict]) -> dict:
    from experiments.view_density import VARIANTS

    from mmpartial.views import ViewConfig

    tau, lo = ViewConfig().rigid_score, VARIANTS["densify"]
    full = [r["score_full_res"] <= tau for r in rows]
    out = {"n": len(rows), "placed_full_res": int(sum(full)),
           "below_minimums_at_full_res": int(sum(r["n_vertices"][0] < lo["min_partial_vertices"]
                                                 or r["n_vertices"][1] < lo["min_full_vertices"] for r in rows))}
    for v in ("off", "densify"):
        placed = [r[v]["placed"] for r in rows]
        out[v] = {"placed": int(sum(placed)), "agree_with_full_res": int(sum(a == b for a, b in zip(placed, full))),
                  "placed_not_at_full_res": int(sum(a and not b for a, b in zip(placed, full)))}
    out["passed"] = (out["below_minimums_at_full_res"] == 0
                     and out["densify"]["agree_with_full_res"] > out["off"]["agree_with_full_res"]
                     and out["densify"]["placed_not_at_full_res"] <= 5)
    return out


def network_density(rows: list[dict]) -> dict:
    """``experiments/network_density.py``'s rule (not adopted there): resample, +0.01 at 10 %, >= -0.005
    at full resolution on the pairs below the working resolution."""
    at100 = [r for r in rows if "on_100" in r]
    out = {"n": len(rows), "on_10": float(np.mean([r["on_10"] for r in rows])),
           "off_10": float(np.mean([r["off_10"] for r in rows])), "n_below_at_100": len(at100),
           "on_100": float(np.mean([r["on_100"] for r in at100])), "off_100": float(np.mean([r["off_100"] for r in at100]))}
    out["passed"] = out["on_10"] >= out["off_10"] + 0.01 and out["on_100"] >= out["off_100"] - 0.005
    return out


def main() -> dict:
    sv_all = load("scan_views")
    sv = distinct(sv_all)
    vd = distinct(load("view_density"))
    out = {"command": "python experiments/distinct_pairs.py",
           "duplicates_dropped": len(sv_all) - len(sv),
           "scan_views": scan_views(sv), "rigid_gate_choice": rigid_gate(sv), "view_density": view_density(vd),
           "network_density": network_density(distinct(load("network_density")))}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    print(json.dumps(main(), indent=1))
