"""The default axiomatic search (region proposals, the rigid-fit choice of session 15) against session 10's
choice among them and the paper's full multi-start
(all 41 starts optimised to convergence, then SHOT selection) and its truncated search, in one run, on
SHREC'16 CUTS shapes (issue 13, item 3).

    python bench/multistart.py [--shapes 4] [--jobs 2] [--out bench/results/multistart.json]

Searches (same shapes, same run, same machine):

* ``default``: the shipped ``RefineConfig``, ``search="proposals"`` (about 200 binary regions
  ranked by cost; of the 10 cheapest the best rigid fit of the partial, refined to the stopping rule);
* ``cost``: session 10's choice (``proposal_select="cost"``: the cheapest 8 refined, the lowest final
  cost); ``--jobs`` processes;
* ``balls``: the paper's starts, truncated (``search="balls"``: every start screened for
  ``screen_iter`` = 5 iterations, the best ``n_keep`` = 2 continued for ``ms_max_iter`` = 80), one
  process (the default before session 10);
* ``full``: the paper's starts, each optimised to convergence (``screen_iter`` = ``max_iter``, the
  stopping rule ``stall_window`` / ``stall_rtol`` ends each), all 41 kept, SHOT selection; ``--jobs``
  processes.

Per shape: wall time, IoU (area-weighted) and the IoU of the all-ones mask. The shapes are the
first of each class in fold 0 (a speed measurement: nothing is chosen on them).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mmpartial.align import RefineConfig  # noqa: E402
from mmpartial.multistart import full_search, multistart  # noqa: E402
from mmpartial.data.shrec16 import list_cuts, load_sample  # noqa: E402
from mmpartial.data.folds import fold_of  # noqa: E402
from mmpartial.operators import lumped_mass  # noqa: E402
from mmpartial.pipeline import normalize_pair  # noqa: E402
from mmpartial.scores import iou  # noqa: E402


def searches(jobs: int) -> dict:
    base = RefineConfig()
    return {"default": dataclasses.replace(base, n_jobs=jobs),
            "cost": dataclasses.replace(base, proposal_select="cost", n_jobs=jobs),
            "balls": dataclasses.replace(base, search="balls"),
            "full": dataclasses.replace(full_search(base), n_jobs=jobs)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--root", type=Path, default=REPO.parent / "shared" / "data" / "shrec16")
    p.add_argument("--shapes", type=int, default=4)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--out", type=Path, default=REPO / "bench" / "results" / "multistart.json")
    a = p.parse_args(argv)
    names, seen = [], set()
    for n in list_cuts(a.root):
        cls = n.split("_")[1]
        if fold_of(n) == 0 and cls not in seen:
            seen.add(cls)
            names.append(n)
    names = names[: a.shapes]
    rows = []
    for n in names:
        s = load_sample(a.root, n)
        mass = lumped_mass(s.full.V, s.full.F)
        partial, full, _ = normalize_pair(s.partial, s.full)
        row = {"name": n, "all_ones_iou": iou(np.ones(s.full.n_vertices, bool), s.gt_full, mass)}
        for key, cfg in searches(a.jobs).items():
            t0 = time.perf_counter()
            r = multistart(partial, full, cfg)
            row[key] = {"iou": iou(r.mask, s.gt_full, mass), "seconds": time.perf_counter() - t0,
                        "n_iter": r.n_iter, "n_starts_optimised": len(r.starts)}
        rows.append(row)
        print(n, {k: (round(v["iou"], 3), round(v["seconds"], 1)) for k, v in row.items() if isinstance(v, dict)},
              flush=True)
    summary = {k: {"mean_iou": float(np.mean([r[k]["iou"] for r in rows])),
                   "median_seconds": float(np.median([r[k]["seconds"] for r in rows]))} for k in searches(1)}
    summary["time_ratio_full_over_default"] = summary["full"]["median_seconds"] / summary["default"]["median_seconds"]
    summary["time_ratio_full_over_balls"] = summary["full"]["median_seconds"] / summary["balls"]["median_seconds"]
    summary["time_ratio_cost_over_default"] = summary["cost"]["median_seconds"] / summary["default"]["median_seconds"]
    summary["mean_all_ones_iou"] = float(np.mean([r["all_ones_iou"] for r in rows]))
    result = {"command": "python bench/multistart.py " + " ".join(argv if argv is not None else sys.argv[1:]),
              "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
                          "load_average_at_end": os.getloadavg()},
              "searches": {k: dataclasses.asdict(v) for k, v in searches(a.jobs).items()},
              "shapes": rows, "summary": summary}
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(result, indent=1))
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
