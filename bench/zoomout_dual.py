"""Time of ``refine: zoomout-dual`` (ZoomOut, then the dual refinement behind its safeguard) against ZoomOut alone, in one run.

    python bench/zoomout_dual.py [--repeats 1] [--n 4]   # -> bench/results/zoomout_dual.json

On the first SHREC'16 CUTS shape of each of the first ``n`` classes of fold 0 (``../shared/data/shrec16``), the
nested fold-0 checkpoint, one thread: ``localize_pair`` as the nested CUTS table and session 23's readings make
the masks (threshold 0.5, no union, no view step, no second opinion) with ``refine`` "zoomout" (the baseline),
"zoomout-dual" (``mmpartial.pipeline.AFTER_ZOOMOUT``: k = 40 per metric on 4000 working vertices) and
"zoomout-dual" with the default refinement settings behind the same safeguard (k = 20, 1500 vertices),
alternately on each pair, after a warm-up pair. Medians over pairs and repeats, and their ratios to ZoomOut's.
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


def main(argv=None) -> int:
    import torch
    from loose_views import machine, time_configs

    from mmpartial.align import RefineConfig
    from mmpartial.data.shrec16 import list_cuts, load_sample
    from mmpartial.inference import make_initializer
    from mmpartial.pipeline import PipelineConfig

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--root", default=str(REPO.parent / "shared" / "data" / "shrec16"))
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument("--n", type=int, default=4)
    p.add_argument("--out", default=str(REPO / "bench" / "results" / "zoomout_dual.json"))
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    load_before = os.getloadavg()
    samples, classes = [], []
    for name in list_cuts(args.root):
        s = load_sample(args.root, name)
        if s.fold == 0 and s.cls not in classes and len(classes) < args.n:
            classes.append(s.cls)
            samples.append(s)
    names = [s.name for s in samples]
    init = make_initializer(REPO / "checkpoints" / "nested_fold0.ckpt", threads=1)
    plain = dict(mask_rule="threshold", union=False, views="off", second_opinion="off")
    configs = {"zoomout": PipelineConfig(refine="zoomout", **plain),
               "zoomout_dual": PipelineConfig(refine="zoomout-dual", **plain),
               "zoomout_dual_k20": PipelineConfig(refine="zoomout-dual", refinement=RefineConfig(safeguard=True), **plain)}
    rows, med = time_configs(names, samples, configs, init, args.repeats)
    out = {"command": "python bench/zoomout_dual.py" + "".join(f" {a}" for a in (argv or sys.argv[1:])),
           "shapes": names, "rows": rows, "median": med,
           "ratio_zoomout_dual_over_zoomout": med["zoomout_dual_s"] / med["zoomout_s"],
           "ratio_zoomout_dual_k20_over_zoomout": med["zoomout_dual_k20_s"] / med["zoomout_s"],
           "machine": machine(load_before)}
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps({k: out[k] for k in ("median", "ratio_zoomout_dual_over_zoomout",
                                          "ratio_zoomout_dual_k20_over_zoomout")}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
