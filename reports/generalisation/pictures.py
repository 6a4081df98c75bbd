"""Best and worst leave-one-subject-out cases as one PNG (reports/generalisation/cases.png).

    python reports/generalisation/pictures.py [--n 3]

Picks the ``n`` highest and lowest network-alone IoUs of ``per_shape.jsonl``, runs each pair's
held-out model (``runs/loso/ckpt/loso_<subject>.ckpt``) on it again, and draws partial | found
region | ground truth.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, default=3)
    p.add_argument("--out", default=str(REPO / "reports" / "generalisation" / "cases.png"))
    a = p.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from mmpartial.cache import OperatorCache
    from mmpartial.data.pairs import load_pairs, list_pairs
    from mmpartial.inference import TorchInitializer
    from mmpartial.viz import draw_mesh, mask_face_colors

    rows = [json.loads(x) for x in (REPO / "reports/generalisation/per_shape.jsonl").read_text().splitlines() if x]
    rows = sorted((r for r in rows if r["setting"] == "loso_network"), key=lambda r: r["iou"])
    picks = rows[-a.n:][::-1] + rows[:a.n]
    fig, ax = plt.subplots(3, len(picks), figsize=(2.7 * len(picks), 7.8), squeeze=False)
    cache = OperatorCache()
    for j, r in enumerate(picks):
        root = REPO / "runs" / "ood" / r["subject"]
        pair = [pp for pp in list_pairs(root) if pp[0] == r["name"]]
        s = load_pairs(root, pair)[0]
        init = TorchInitializer(REPO / "runs" / "loso" / "ckpt" / f"loso_{r['subject']}.ckpt", cache=cache)
        res = init.predict(s.partial, s.full)
        draw_mesh(ax[0, j], s.partial.V, s.partial.F, mask_face_colors(s.partial.F, np.ones(s.partial.n_vertices, bool)))
        draw_mesh(ax[1, j], s.full.V, s.full.F, mask_face_colors(s.full.F, res.mask))
        draw_mesh(ax[2, j], s.full.V, s.full.F, mask_face_colors(s.full.F, s.gt_full))
        ax[0, j].set_title(f"{'best' if j < a.n else 'worst'}: {r['subject']} {r['kind']}\nIoU {r['iou']:.2f} "
                           f"(all-ones {r['all_ones_iou']:.2f})", fontsize=8)
    for i, t in enumerate(("partial (moved)", "found (held-out model)", "ground truth")):
        ax[i, 0].text(-0.1, 0.5, t, transform=ax[i, 0].transAxes, rotation=90, va="center", fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out, dpi=80)
    print(a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
