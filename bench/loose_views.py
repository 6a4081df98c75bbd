"""Time of the view step's loose-view choice by features (session 19) against the fit's own choice, in one run.

    python bench/loose_views.py [--repeats 2]   # -> bench/results/loose_views.json

On the SHREC'16 CUTS pairs that the default pipeline places by a loosely fitted single view
(``../shared/data/shrec16``; the 3 shapes of ``reports/eval/nested/views_second_opinion_per_shape.jsonl``
with ``views_region`` "view"; shipped model, one thread): ``localize_pair`` with the defaults
(``view.loose_choice`` "features": one network pass for the vertex features and the agreement of the 20
hypotheses) and with ``loose_choice: fit`` (the baseline, the choice before session 19), alternately on
each pair, after a warm-up pair. Medians over pairs and repeats, and their ratio.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
# bench/ holds onnx.py: keep this folder off sys.path so that `import onnx` finds the package
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
sys.path.insert(0, str(REPO))

RECORDS = REPO / "reports" / "eval" / "nested" / "views_second_opinion_per_shape.jsonl"


def main(argv=None) -> int:
    import torch

    from mmpartial.data.shrec16 import load_sample
    from mmpartial.inference import make_initializer, shipped_model
    from mmpartial.pipeline import PipelineConfig
    from mmpartial.views import ViewConfig

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--root", default=str(REPO.parent / "shared" / "data" / "shrec16"))
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--out", default=str(REPO / "bench" / "results" / "loose_views.json"))
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    load_before = os.getloadavg()
    names = [r["shape"] for r in map(json.loads, RECORDS.open()) if r["views_region"] == "view"]
    init = make_initializer(shipped_model(), threads=1)
    configs = {"features": PipelineConfig(), "fit": PipelineConfig(view=ViewConfig(loose_choice="fit"))}
    samples = [load_sample(args.root, n) for n in names]
    rows, med = time_configs(names, samples, configs, init, args.repeats)
    out = {"command": "python bench/loose_views.py" + "".join(f" {a}" for a in (argv or sys.argv[1:])),
           "shapes": names, "rows": rows, "median": med, "ratio_features_over_fit": med["features_s"] / med["fit_s"],
           "machine": machine(load_before)}
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps({k: out[k] for k in ("median", "ratio_features_over_fit")}, indent=1))
    return 0


def time_configs(names: list, samples: list, configs: dict, init, repeats: int) -> tuple[list, dict]:
    """(rows, medians): ``localize_pair`` under each of ``configs`` ({key: PipelineConfig}) alternately on each
    sample, ``repeats`` times, after a warm-up on the first with the last config; per row the seconds in all
    (``<key>_s``) and in the view step (``<key>_views_s``) and what placed the pair (``<key>_placed``)."""
    from mmpartial.pipeline import localize_pair

    last = list(configs.values())[-1]
    localize_pair(samples[0].partial, samples[0].full, last, initializer=init)   # warm-up
    rows = []
    for rep in range(repeats):
        for name, s in zip(names, samples):
            row = {"shape": name, "repeat": rep}
            for key, cfg in configs.items():
                t0 = time.perf_counter()
                r = localize_pair(s.partial, s.full, cfg, initializer=init)
                row[f"{key}_s"], row[f"{key}_views_s"] = time.perf_counter() - t0, r.seconds.get("views")
                row[f"{key}_placed"] = r.views_region
            rows.append(row)
            print(json.dumps(row), flush=True)
    keys = [f"{k}{t}" for k in configs for t in ("_s", "_views_s")]
    return rows, {k: float(np.median([r[k] for r in rows])) for k in keys   # no view step: no views_s
                  if all(r[k] is not None for r in rows)}


def machine(load_before) -> dict:
    """The machine record of a one-thread bench run."""
    return {"platform": platform.platform(), "processor": platform.processor(), "cpus": os.cpu_count(),
            "loadavg_before": load_before, "loadavg_after": os.getloadavg(), "torch_threads": 1}


if __name__ == "__main__":
    raise SystemExit(main())
