"""Which converged start should the full multi-start choose? (issue 13, item 3)

    python experiments/multistart_selection.py run --set validation --shard 0/2 [--out runs/multistart_selection]
    python experiments/multistart_selection.py run --set cuts --shard 1/2
    python experiments/multistart_selection.py summary     # -> reports/eval/multistart/selection{.json,_per_pair.jsonl}
    python experiments/multistart_selection.py check       # selection.json recomputed from the per-pair lines

With every one of the 41 starts optimised to convergence (``screen_iter`` = ``max_iter``, all kept),
the search on all 120 CUTS shapes scores 0.597 and the true region is cheaper than the chosen one in
71: either no start reaches the true region, or the selection (SHOT descriptors projected on the
eigenfunctions, the paper's rule) picks another. ``run`` repeats the full search per pair and keeps,
for every start, its final cost, its SHOT distance, the binary-mask cost of its mask
(:meth:`mmpartial.align.Refiner.mask_cost`), its area fraction and, for evaluation only, its IoU
(one JSON per pair in ``<out>/<set>/``, resumable). ``summary`` scores selection rules that use no
ground truth: ``shot`` (the default), ``cost``, ``mask_cost``, ``area`` (area fraction nearest the
partial's), and rank sums of these, against the oracle (the best start's IoU, an upper bound).

The rule is chosen on ``validation`` (the nested validation pairs: engine plane cuts of the SHREC'16
null shapes, ``configs/train/nested.yaml``; no CUTS partial) and only reported on ``cuts``.
"""
from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mmpartial.align import Refiner  # noqa: E402
from mmpartial.multistart import full_search, multistart  # noqa: E402
from mmpartial.operators import face_areas, lumped_mass  # noqa: E402
from mmpartial.pipeline import normalize_pair  # noqa: E402
from mmpartial.scores import iou  # noqa: E402

SETS = ("validation", "cuts")
CRITERIA = ("shot", "cost", "mask_cost", "area", "consensus")
OUT = REPO / "reports" / "eval" / "multistart" / "selection.json"
LINES = OUT.with_name("selection_per_pair.jsonl")  # one line per pair: its starts, each with its agreement


def samples(which: str):
    """(name, partial, full, gt_full) of a set, in a fixed order."""
    if which == "validation":
        from mmpartial.models.datamodule import nested_validation
        from mmpartial.models.train_settings import load_settings

        cfg = load_settings(REPO / "configs" / "train" / "nested.yaml", [])
        for s in nested_validation(cfg.data, progress=False):
            yield s.name, s.partial, s.full, s.gt_full
    else:
        from mmpartial.data.shrec16 import list_cuts, load_sample

        root = REPO.parent / "shared" / "data" / "shrec16"
        for n in list_cuts(root):
            s = load_sample(root, n)
            yield n, s.partial, s.full, s.gt_full


def run_pair(name, partial, full, gt) -> dict:
    mass = lumped_mass(full.V, full.F)
    p_n, f_n, _ = normalize_pair(partial, full)
    t0 = time.perf_counter()
    r = Refiner(p_n, f_n, full_search())
    res = multistart(p_n, f_n, r.cfg, refiner=r, gt_mask=gt)
    seconds = time.perf_counter() - t0
    p_frac = float(face_areas(p_n.V, p_n.F).sum() / face_areas(f_n.V, f_n.F).sum())
    starts, masks = [], []
    for info in res.starts:
        mask, _ = r.to_mask(info["x"])
        masks.append(mask)
        starts.append({"start": info["start"], "cost": info["cost"], "shot": info["shot"],
                       "mask_cost": r.mask_cost(mask), "area_fraction": float(mass[mask].sum() / mass.sum()),
                       "iou": iou(mask, gt, mass), "chosen": bool(info["chosen"])})
    rec = {"name": name, "partial_area_fraction": p_frac, "gt_mask_cost": res.gt_mask_cost,
           "all_ones_iou": iou(np.ones_like(gt), gt, mass), "seconds": seconds, "starts": starts}
    return rec, np.asarray(masks), mass


def run(which: str, shard: str, out: Path) -> None:
    i, n = (int(x) for x in shard.split("/"))
    folder = out / which
    folder.mkdir(parents=True, exist_ok=True)
    for j, (name, partial, full, gt) in enumerate(samples(which)):
        path = folder / f"{name}.json"
        if j % n != i or path.exists():
            continue
        rec, masks, mass = run_pair(name, partial, full, gt)
        np.savez_compressed(path.with_suffix(".npz"), masks=masks, mass=mass.astype(np.float32))
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(rec))
        tmp.replace(path)
        chosen = next(s for s in rec["starts"] if s["chosen"])
        print(f"{which} {name}: chosen {chosen['iou']:.3f}, best {max(s['iou'] for s in rec['starts']):.3f}, "
              f"{rec['seconds']:.0f} s", flush=True)


def agreement(masks: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """(S,) mean area-weighted IoU of each start's mask (S, n) with the other starts' masks."""
    m = masks.astype(np.float64) * mass[None, :]
    inter = m @ masks.T.astype(np.float64)
    area = m.sum(axis=1)
    union = area[:, None] + area[None, :] - inter
    J = np.divide(inter, union, out=np.zeros_like(inter), where=union > 0)
    np.fill_diagonal(J, 0.0)
    return J.sum(axis=1) / max(len(masks) - 1, 1)


def scores(rec: dict) -> dict:
    """Per criterion, a score to minimise for each start of a pair record (``consensus``: the
    negated agreement with the other starts' masks, :func:`agreement`)."""
    st = rec["starts"]
    return {"shot": np.array([s["shot"] for s in st]), "cost": np.array([s["cost"] for s in st]),
            "mask_cost": np.array([s["mask_cost"] for s in st]),
            "area": np.array([abs(s["area_fraction"] - rec["partial_area_fraction"]) for s in st]),
            "consensus": -np.array([s["agreement"] for s in st])}


def rules() -> list[tuple[str, ...]]:
    """Single criteria and the rank sums of every pair and triple of them."""
    return [c for k in (1, 2, 3) for c in itertools.combinations(CRITERIA, k)]


def pick(rec: dict, rule: tuple[str, ...]) -> int:
    sc = scores(rec)
    ranks = sum(np.argsort(np.argsort(sc[c], kind="stable"), kind="stable") for c in rule)
    return int(np.argmin(ranks))


def evaluate(recs: list[dict]) -> dict:
    out = {"n": len(recs), "all_ones_iou": float(np.mean([r["all_ones_iou"] for r in recs])),
           "oracle_iou": float(np.mean([max(s["iou"] for s in r["starts"]) for r in recs])),
           "recorded_choice_iou": float(np.mean([next(s["iou"] for s in r["starts"] if s["chosen"]) for r in recs])),
           "median_seconds": float(np.median([r["seconds"] for r in recs])),
           "truth_cheaper_than_every_start": int(sum(r["gt_mask_cost"] < min(s["mask_cost"] for s in r["starts"])
                                                      for r in recs)),
           "rules": {}}
    for rule in rules():
        out["rules"]["+".join(rule)] = float(np.mean([r["starts"][pick(r, rule)]["iou"] for r in recs]))
    return out


def collect(out: Path) -> list[dict]:
    """The pair records of ``out`` (both sets), each start with its :func:`agreement`."""
    lines = []
    for which in SETS:
        for p in sorted((out / which).glob("*.json")):
            rec = json.loads(p.read_text())
            z = np.load(p.with_suffix(".npz"))
            for st, a in zip(rec["starts"], agreement(z["masks"], z["mass"].astype(np.float64))):
                st["agreement"] = float(a)
            lines.append({"set": which, **rec})
    return lines


def summary(lines: list[dict]) -> dict:
    result = {"command": "python experiments/multistart_selection.py run --set {validation,cuts} --shard i/2; "
                         "python experiments/multistart_selection.py summary",
              "records": str(LINES.relative_to(REPO)), "search": dataclasses.asdict(full_search()), "sets": {}}
    for which in SETS:
        recs = [r for r in lines if r["set"] == which]
        if recs:
            result["sets"][which] = evaluate(recs)
    return choose_on_validation(result)


def choose_on_validation(result: dict) -> dict:
    """``result`` (``{"sets": {set: {"rules": {rule: IoU}}}}``) with the rule of best validation IoU
    (ties to SHOT) and, when CUTS was run, that rule's and SHOT's CUTS IoU."""
    val = result["sets"].get("validation")
    if val:
        best = max(val["rules"], key=lambda k: (val["rules"][k], k == "shot"))
        result["chosen_on_validation"] = best
        if "cuts" in result["sets"]:
            cuts = result["sets"]["cuts"]
            result["cuts_with_chosen_rule"] = cuts["rules"][best]
            result["cuts_with_shot"] = cuts["rules"]["shot"]
    return result


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("what", choices=("run", "summary", "check"))
    p.add_argument("--set", choices=SETS, default="validation")
    p.add_argument("--shard", default="0/1")
    p.add_argument("--out", type=Path, default=REPO / "runs" / "multistart_selection")
    a = p.parse_args(argv)
    if a.what == "run":
        run(a.set, a.shard, a.out)
        return 0
    if a.what == "check":
        lines = [json.loads(x) for x in LINES.read_text().splitlines() if x]
        ok = json.loads(OUT.read_text())["sets"] == json.loads(json.dumps(summary(lines)["sets"]))
        print(f"{OUT.name} {'matches' if ok else 'does NOT match'} {LINES.name}")
        return 0 if ok else 1
    lines = collect(a.out)
    LINES.write_text("".join(json.dumps(r) + "\n" for r in lines))
    res = summary(lines)
    OUT.write_text(json.dumps(res, indent=1) + "\n")
    print(json.dumps({k: v for k, v in res.items() if k != "search"}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
