"""Time of the view step's rigid image by feature agreement (session 20) against the pipeline without it, in one run.

    python bench/rigid_agreement.py [--repeats 2] [--n 4]   # -> bench/results/rigid_agreement.json

On SHREC'16 CUTS pairs the view step leaves to the network path (``../shared/data/shrec16``; from
``reports/generalisation/rigid_agreement_per_pair.jsonl``, set ``cuts-1``, re-run pairs: the first
``n / 2`` that the new branch places and the first ``n / 2`` it leaves; shipped model, one thread):
``localize_pair`` with the defaults (``view.rigid_agreement`` 0.488: one network pass for the vertex features
and one agreement; a placed pair skips the network path) and with ``rigid_agreement: null`` (the baseline,
the default before session 20), alternately on each pair, after a warm-up pair. Medians over pairs and
repeats, and their ratio. The shipped model, not the nested checkpoints of the reading, so a pair may be
placed differently here: each row says what placed it.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# bench/ holds onnx.py: keep this folder off sys.path so that `import onnx` finds the package
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))

RECORDS = REPO / "reports" / "generalisation" / "rigid_agreement_per_pair.jsonl"


def main(argv=None) -> int:
    import torch
    from loose_views import machine, time_configs

    from mmpartial.data.shrec16 import load_sample
    from mmpartial.inference import make_initializer, shipped_model
    from mmpartial.pipeline import PipelineConfig
    from mmpartial.views import ViewConfig

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--root", default=str(REPO.parent / "shared" / "data" / "shrec16"))
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--n", type=int, default=4)
    p.add_argument("--out", default=str(REPO / "bench" / "results" / "rigid_agreement.json"))
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    load_before = os.getloadavg()
    rerun = [r for r in map(json.loads, RECORDS.open()) if r["set"] == "cuts-1" and r["rerun"]]
    names = [r["name"] for r in rerun if r["views_region"] == "rigid_features"][: args.n // 2] + \
            [r["name"] for r in rerun if r["views_region"] is None][: args.n - args.n // 2]
    init = make_initializer(shipped_model(), threads=1)
    configs = {"agreement": PipelineConfig(), "without": PipelineConfig(view=ViewConfig(rigid_agreement=None))}
    samples = [load_sample(args.root, n) for n in names]
    rows, med = time_configs(names, samples, configs, init, args.repeats)
    out = {"command": "python bench/rigid_agreement.py" + "".join(f" {a}" for a in (argv or sys.argv[1:])),
           "shapes": names, "rows": rows, "median": med,
           "ratio_agreement_over_without": med["agreement_s"] / med["without_s"], "machine": machine(load_before)}
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps({k: out[k] for k in ("median", "ratio_agreement_over_without")}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
