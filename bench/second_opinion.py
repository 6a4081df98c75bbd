"""Time of the default pipeline with and without its second opinion (step 7), in one run.

    python bench/second_opinion.py [--shapes 6]   # -> bench/results/second_opinion.json

On SHREC'16 CUTS pairs the view step does not place (``../shared/data/shrec16``, every 10th shape, the
first ``--shapes`` of them that are not placed; shipped model, one thread): ``localize_pair`` with the
defaults (``second_opinion: proposals``) and with ``second_opinion: off`` (the baseline), alternately on
each pair, and the step's own time (``seconds["second_opinion"]``: the axiomatic search and two rigid
fits); since session 17 also ``second_opinion: image`` (the option: the same search and fits, and the
fitted partial's image where the step takes). One run each after a warm-up pair; medians and the ratios.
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


def main(argv=None) -> int:
    import torch

    from mmpartial.data.shrec16 import list_cuts, load_sample
    from mmpartial.inference import make_initializer, shipped_model
    from mmpartial.pipeline import PipelineConfig, localize_pair

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--root", default=str(REPO.parent / "shared" / "data" / "shrec16"))
    p.add_argument("--shapes", type=int, default=6)
    p.add_argument("--out", default=str(REPO / "bench" / "results" / "second_opinion.json"))
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    load_before = os.getloadavg()
    init = make_initializer(shipped_model(), threads=1)
    rows = []
    for name in list_cuts(args.root)[::10]:
        if len(rows) == args.shapes:
            break
        s = load_sample(args.root, name)
        if not rows:  # warm-up: imports, first solves
            localize_pair(s.partial, s.full, PipelineConfig(second_opinion="off"), initializer=init)
        t0 = time.perf_counter()
        on = localize_pair(s.partial, s.full, PipelineConfig(), initializer=init)
        t1 = time.perf_counter()
        if on.views_region is not None:
            continue  # placed by the view step: step 7 does not run
        localize_pair(s.partial, s.full, PipelineConfig(second_opinion="off"), initializer=init)
        t2 = time.perf_counter()
        localize_pair(s.partial, s.full, PipelineConfig(second_opinion="image"), initializer=init)
        t3 = time.perf_counter()
        rows.append({"name": name, "n_full": s.full.n_vertices, "default_s": t1 - t0, "off_s": t2 - t1,
                     "image_s": t3 - t2, "step_s": on.seconds["second_opinion"], "taken": on.second_opinion["taken"]})
        print(json.dumps(rows[-1]), flush=True)
    med = {k: float(np.median([r[k] for r in rows])) for k in ("default_s", "off_s", "image_s", "step_s")}
    med["ratio_default_over_off"] = float(np.median([r["default_s"] / r["off_s"] for r in rows]))
    med["ratio_image_over_default"] = float(np.median([r["image_s"] / r["default_s"] for r in rows]))
    out = {"command": "python bench/second_opinion.py " + " ".join(argv if argv is not None else sys.argv[1:]),
           "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count(), "torch": torch.__version__,
                       "loadavg_before": load_before, "loadavg": os.getloadavg()},
           "median": med, "shapes": rows}
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(med, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
