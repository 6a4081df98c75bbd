"""The full multi-start's converged starts, chosen by agreement with the network (issues 12 and 13).

    python experiments/multistart_network_choice.py run [--shard i/n]   # resumable
    python experiments/multistart_network_choice.py summary            # -> reports/eval/nested/multistart_network_choice.json

From the true region the dual refinement keeps 0.84 on engine pairs (``dual_from_truth.py``); from
the network's masks or the default pipeline's region it does not. The full multi-start (41 starts,
each to convergence) reaches near the truth in many pairs, but SHOT picks poorly. Here the network
chooses instead: the converged start whose mask has the highest soft IoU with the network's
probability (area-weighted, ``sum p m A / sum (p + m - p m) A``). On the procedural subjects
(:mod:`experiments.pair_sets`, shipped model: subjects it never saw), beside the SHOT choice, the
oracle, the network's threshold mask and the default pipeline. The rule, written before any run: worth
a follow-up if the network's choice beats both the network mask and the default pipeline by at
least 0.02. Per pair: ``multistart_network_choice_per_pair.jsonl``.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.pair_sets import initializer, samples  # noqa: E402
from experiments.records import done, pending, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "multistart_network_choice_per_pair.jsonl"
SUMMARY = OUT / "multistart_network_choice.json"
GAIN = 0.02
KEYS = ("network", "default", "shot", "network_choice", "oracle", "all_ones")


def soft_iou(p: np.ndarray, m: np.ndarray, mass: np.ndarray) -> float:
    m = m.astype(float)
    return float((p * m * mass).sum() / max(((p + m - p * m) * mass).sum(), 1e-12))


def run(spec: str) -> None:
    from experiments.multistart_selection import run_pair
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou

    finished = done(LINES, "name")
    with LINES.open("a") as f:
        for name, kind, ckpt, partial, full, gt in pending(samples("procedural"), spec, finished, lambda t: (t[0],)):
            init = initializer(ckpt)
            rec, masks, mass = run_pair(name, partial, full, gt)
            d = localize_pair(partial, full, PipelineConfig(second_opinion="off"), initializer=init)
            p = d.prob
            agree = [soft_iou(p, m, mass) for m in masks]
            ious = [s["iou"] for s in rec["starts"]]
            row = {"name": name, "kind": kind, "network": iou(p >= 0.5, gt, mass), "default": iou(d.mask, gt, mass),
                   "shot": next(s["iou"] for s in rec["starts"] if s["chosen"]),
                   "network_choice": ious[int(np.argmax(agree))], "oracle": max(ious),
                   "all_ones": rec["all_ones_iou"], "agreement": agree, "start_iou": ious, "seconds": rec["seconds"]}
            print(json.dumps(row), file=f, flush=True)
            print(name, {k: round(row[k], 3) for k in KEYS}, flush=True)


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    kinds = sorted({r["kind"] for r in rows})
    out = {"command": "python experiments/multistart_network_choice.py run && ... summary",
           "pairs": "experiments/pair_sets.py procedural", "n": len(rows),
           **{k: float(np.mean([r[k] for r in rows])) for k in KEYS},
           "per_kind": {kd: {k: float(np.mean([r[k] for r in rows if r["kind"] == kd])) for k in KEYS} for kd in kinds}}
    out["rule"] = f"worth a follow-up if network_choice >= max(network, default) + {GAIN}"
    out["passed"] = bool(out["network_choice"] >= max(out["network"], out["default"]) + GAIN)
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


def main(argv=None) -> int:
    return run_summary_main(__doc__, run, summary, argv)


if __name__ == "__main__":
    raise SystemExit(main())
