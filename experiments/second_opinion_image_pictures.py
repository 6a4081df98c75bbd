"""Pictures of step 7's two regions on the validation pairs of ``second_opinion_image.py``.

    python experiments/second_opinion_image_pictures.py   # -> reports/eval/nested/second_opinion_image.png

The pairs, fixed by rule on the committed records: among those step 7 takes, the one where the image
gains most over the search's region (a good case) and the one where it loses most (a bad case). Each
row: the partial, the ground truth on the full shape, the search's region, the fitted partial's image
(red: the region), with their IoU. The regions are re-made by the library's step 7
(:func:`mmpartial.pipeline.search_and_fits`, :func:`mmpartial.pipeline.opinion_region`).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments import second_opinion_image as soi  # noqa: E402

PNG = soi.OUT / "second_opinion_image.png"


def chosen() -> list:
    """(record, caption) of the best and the worst taken pair by image minus search's region."""
    rows = [r for r in soi.measured_rows() if r["taken"]]
    gain = lambda r: r["image"] - r["proposals"]  # noqa: E731
    return [(max(rows, key=gain), "largest gain"), (min(rows, key=gain), "largest loss")]


def sample_of(row: dict):
    """The (Sample, checkpoint) of a record, re-drawn as its set was."""
    which = row["set"]
    items = soi.earlier_items() if which in soi.EARLIER else soi.fresh_items(which)
    for w, s, ckpt, _ in items:
        if w == which and s.name == row["name"]:
            return s, ckpt
    raise SystemExit(f"{row['name']}: not in its set any more")


def main() -> int:
    from experiments.pair_sets import initializer

    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair, normalize_pair, opinion_region, search_and_fits
    from mmpartial.scores import iou
    from mmpartial.viz import render_masks

    panels = []
    for row, what in chosen():
        s, ckpt = sample_of(row)
        partial, full, gt = s.partial, s.full, s.gt_full
        mass = lumped_mass(full.V, full.F)
        d = localize_pair(partial, full, PipelineConfig(second_opinion="off"), initializer=initializer(ckpt))
        p_n, f_n, _ = normalize_pair(partial, full)
        search, _, fit = search_and_fits(p_n, f_n, d.mask, PipelineConfig())
        image = opinion_region(p_n, f_n, search, fit, PipelineConfig(second_opinion="image"))
        panels += [(partial.V, partial.F, None, f"{s.name} ({what})"),
                   (full.V, full.F, gt, "ground truth"),
                   (full.V, full.F, search, f"search's region, IoU {iou(search, gt, mass):.3f}"),
                   (full.V, full.F, image, f"fitted partial's image, IoU {iou(image, gt, mass):.3f}")]
        print(json.dumps({"name": s.name, "what": what, "search": iou(search, gt, mass), "image": iou(image, gt, mass),
                          "recorded": {"proposals": row["proposals"], "image": row["image"]}}))
    render_masks(PNG, panels, ncols=4, title="step 7: the search's region or the image of the partial fitted onto it")
    print(PNG)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
