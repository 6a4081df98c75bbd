"""Exploratory comparison of refinement settings on a few SHREC'16 shapes (used to pick defaults
before the committed experiments; see docs/refinement.md, "How the defaults were chosen").

    python experiments/refinement_explore.py cuts_cat_shape_4,cuts_david_shape_7,cuts_dog_shape_1 '{"area_weight": 0}' erode3,dilate3

Args: comma-separated names, a JSON dict of RefineConfig overrides, comma-separated inits
(gt, erode3, dilate3). Prints initial -> refined IoU, region area / GT area, cost, time and the
ratio of the first three Hamiltonian eigenvalues to their targets.
"""
import json
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from mmpartial.align import RefineConfig, Refiner, x_from_mask  # noqa: E402
from mmpartial.data.corrupt import corrupt_gt  # noqa: E402
from mmpartial.data.shrec16 import load_sample  # noqa: E402
from mmpartial.operators import lumped_mass  # noqa: E402
from mmpartial.scores import iou  # noqa: E402

DATA = os.environ.get("MMPARTIAL_DATA", str(Path(__file__).resolve().parents[2] / "shared" / "data"))
ROOT = os.path.join(DATA, "shrec16")


def main():
    names = sys.argv[1].split(",")
    over = json.loads(sys.argv[2])
    labels = sys.argv[3].split(",")
    tot = {}
    for name in names:
        s = load_sample(ROOT, name)
        mass = lumped_mass(s.full.V, s.full.F)
        cfg = RefineConfig(**over)
        r = Refiner(s.partial, s.full, cfg)
        inits = {"gt": s.gt_full, **{f"{kind}3": corrupt_gt(s.gt_full, s.full.V, s.full.F, mass, kind, rings=3)
                                     for kind in ("erode", "dilate")}}
        for label in labels:
            init = inits[label]
            x0 = x_from_mask(r.work.mask_to_work(init), cfg.x_in, cfg.x_out)
            res = r.run(x0)
            a, b_ = iou(init, s.gt_full, mass), iou(res.mask, s.gt_full, mass)
            area = lambda m: (mass * m).sum()  # noqa: E731
            tot.setdefault(label, []).append((a, b_, res.seconds))
            ratios = {m: (r.module.last[m][:3].numpy() / r.targets[m][:3]).round(3) for m in r.module.metrics}
            print(f"{name} {label} {a:.3f} -> {b_:.3f} area init/gt {area(init) / area(s.gt_full):.2f} "
                  f"res/gt {area(res.mask) / area(s.gt_full):.2f} cost {res.cost:.2g} t={res.seconds:.1f} "
                  f"it={res.n_iter}", ratios, flush=True)
    for k, v in tot.items():
        print("MEAN", k, "initial IoU, refined IoU, seconds:", np.array(v).mean(0).round(3))


if __name__ == "__main__":
    main()
