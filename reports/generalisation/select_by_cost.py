"""Can the dual-spectra cost choose between the learned region and the axiomatic multi-start?

    python reports/generalisation/select_by_cost.py validation   # training-side pairs: the choice
    python reports/generalisation/select_by_cost.py test         # leave-one-subject-out test sets
    python reports/generalisation/select_by_cost.py summary      # both JSONL logs -> select_by_cost.json

The multi-start (`multistart.multistart`, RefineConfig defaults, mode dual) needs no network, so it runs
once per pair. On a pair, each candidate region gets the binary-mask dual-spectra cost
(`Refiner.mask_cost`: the region as a step potential against the partial's Dirichlet targets; no
ground truth involved) on the same Refiner:

* ``default``: the default pipeline's region (expected-IoU network mask ∪ ZoomOut), from the
  network probabilities and ZoomOut masks of dump_predictions.py (one per leave-one-subject-out
  model that has a dump for the pair);
* ``multistart``: the axiomatic multi-start's region;
* ``all_ones``: the whole full shape (a trivial baseline, here also a candidate).

Rules scored from the costs: ``min_cost`` (the cheaper of default and multi-start), ``min_cost3``
(of all three) and ``oracle`` (the better of default and multi-start by IoU: a bound, not a method).

``validation``: dump_predictions.py's validation split (engine pairs, seed 1000, of the seven
training subjects of each model ``loso_cat``, ``loso_centaur``, ``loso_david``, and the procedural
subjects). ``test``: ``loso_<s>`` on ``runs/ood/<s>``. One JSON line per (model, pair) in
``runs/select_by_cost/<split>.jsonl``; the multi-start per pair in ``runs/select_by_cost/<split>/``
(both resumable).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

from mmpartial.align import Refiner  # noqa: E402
from mmpartial.multistart import multistart  # noqa: E402
from mmpartial.align_settings import RefineConfig  # noqa: E402
from mmpartial.cache import OperatorCache  # noqa: E402
from mmpartial.data.pairs import load_pairs  # noqa: E402
from mmpartial.data.sources import SUBJECTS  # noqa: E402
from mmpartial.graph import expected_iou_cut  # noqa: E402
from mmpartial.scores import iou  # noqa: E402

RUNS = REPO / "runs" / "select_by_cost"
DUMPS = REPO / "runs" / "mask_rules"
OUT = REPO / "reports" / "generalisation"
CANDIDATES = ("default", "multistart", "all_ones")


def samples_for(split: str, data: Path) -> list:
    """(sample, [dump files of the models that saw it]) for the split."""
    if split == "validation":
        from validate import validation_sets

        sets = validation_sets(data, OperatorCache())
        pool = sets["synthetic"] + sets["engine"]
        return [(s, sorted((DUMPS / split).glob(f"*/{s.name}.npz"))) for s in pool]
    out = []
    for subj in SUBJECTS:
        meta = {m["name"]: m for m in map(json.loads, open(REPO / "runs" / "ood" / subj / "meta.jsonl"))}
        for s in load_pairs(REPO / "runs" / "ood" / subj):
            s.meta = meta[s.name]
            out.append((s, sorted((DUMPS / split / subj).glob(f"{s.name}.npz"))))
    return out


def run_pair(s, dumps: list[Path], cfg: RefineConfig, split: str) -> list[dict]:
    ms_file = RUNS / split / f"{s.name}.npz"
    refiner = Refiner(s.partial, s.full, cfg)
    if ms_file.is_file():
        m = np.load(ms_file)
        ms_mask, ms_s = m["mask"], float(m["seconds"])
    else:
        t0 = time.perf_counter()
        ms_mask = multistart(s.partial, s.full, cfg, refiner=refiner).mask
        ms_s = time.perf_counter() - t0
        ms_file.parent.mkdir(parents=True, exist_ok=True)
        tmp = ms_file.with_name(ms_file.stem + ".part.npz")
        np.savez(tmp, mask=ms_mask, seconds=ms_s)
        tmp.replace(ms_file)
    rows = []
    for f in dumps:
        d = np.load(f)
        gt, mass = d["gt"], d["mass"]
        if gt.shape != ms_mask.shape or not np.array_equal(gt, s.gt_full):
            raise RuntimeError(f"{f}: its full shape differs from pair {s.name}'s (dump made from other data?)")
        masks = {"default": d["zoomout"] | expected_iou_cut(d["prob"], mass), "multistart": ms_mask,
                 "all_ones": np.ones(gt.size, bool)}
        row = {"split": split, "model": f"loso_{f.parent.name}", "name": s.name, "subject": s.cls,
               "kind": str(d["kind"]), "multistart_s": ms_s}
        row.update({k: iou(m, gt, mass) for k, m in masks.items()})
        row["cost"] = {k: refiner.mask_cost(m) for k, m in masks.items()}
        rows.append(row)
    return rows


def _finite(c: dict) -> dict:
    return {k: (v if np.isfinite(v) else float("inf")) for k, v in c.items()}


def choose(row: dict, among) -> str:
    c = _finite(row["cost"])
    return min(among, key=lambda k: c[k])


def summarize(rows: list[dict]) -> dict:
    def block(rs):
        out = {k: float(np.mean([r[k] for r in rs])) for k in CANDIDATES}
        out["min_cost"] = float(np.mean([r[choose(r, ("default", "multistart"))] for r in rs]))
        out["min_cost3"] = float(np.mean([r[choose(r, CANDIDATES)] for r in rs]))
        out["oracle"] = float(np.mean([max(r["default"], r["multistart"]) for r in rs]))
        out["multistart_chosen"] = int(sum(choose(r, ("default", "multistart")) == "multistart" for r in rs))
        out["n"] = len(rs)
        return out

    res = block(rows)
    res["per_kind"] = {k: block([r for r in rows if r["kind"] == k]) for k in sorted({r["kind"] for r in rows})}
    res["multistart_median_s"] = float(np.median([r["multistart_s"] for r in rows]))
    return res


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("split", choices=["validation", "test", "summary"])
    p.add_argument("--data", default=str(REPO.parent / "shared" / "data"))
    a = p.parse_args(argv)
    RUNS.mkdir(parents=True, exist_ok=True)
    if a.split != "summary":
        log = RUNS / f"{a.split}.jsonl"
        done = {r["name"] for r in map(json.loads, log.open())} if log.is_file() else set()
        cfg = RefineConfig()
        for s, dumps in samples_for(a.split, Path(a.data)):
            if s.name in done or not dumps:
                continue
            rows = run_pair(s, dumps, cfg, a.split)
            with log.open("a") as fh:
                fh.write("".join(json.dumps(r) + "\n" for r in rows))
            print(s.name, {k: round(rows[0][k], 3) for k in CANDIDATES}, flush=True)
        return 0
    result = {"command": "python reports/generalisation/select_by_cost.py {validation,test,summary}",
              "rule": "min_cost: the cheaper of the default pipeline's region and the multi-start's by "
                      "Refiner.mask_cost (RefineConfig defaults)"}
    records = []
    for split in ("validation", "test"):
        log = RUNS / f"{split}.jsonl"
        if log.is_file():
            rows = [json.loads(x) for x in log.open()]
            result[split] = summarize(rows)
            records += rows
    if "validation" in result:
        v = result["validation"]
        result["chosen_on_validation"] = max(("default", "min_cost", "min_cost3"), key=lambda k: v[k])
    (OUT / "select_by_cost.json").write_text(json.dumps(result, indent=1))
    (OUT / "select_by_cost_per_shape.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    print(json.dumps({k: v for k, v in result.items() if k in ("validation", "test", "chosen_on_validation")},
                     indent=1)[:3000])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
