"""Pictures of session 19's loose-view choice on the leave-one-subject-out test pairs.

    python experiments/views_features_pictures.py   # -> reports/eval/nested/views_features.png

The pairs, fixed by rule on the committed ``views_features`` LOSO records: the one where the rank sum of
fit and feature agreement gains most over the fit's own choice (a good case) and the one where it loses
most (a bad case). Each row: the partial, the ground truth on the full shape, the fit's camera's view and
the chosen camera's view (red: the region), with their IoU. The regions are re-made by the library
(:func:`experiments.loose_views.loose_fits`, :mod:`mmpartial.view_choice`) with the subject's own
leave-one-subject-out model.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

from experiments import views_features as vf  # noqa: E402

PNG = vf.OUT / "views_features.png"


def chosen() -> list:
    """(record, caption) of the LOSO pairs of largest gain and largest loss, fit + features minus fit."""
    rows = [r for r in map(json.loads, vf.LINES.open()) if r["set"] == "loso" and r["placed"] == "view"]
    gain = lambda r: r["fit+cos"] - r["fit"]  # noqa: E731
    return [(max(rows, key=gain), "largest gain"), (min(rows, key=gain), "largest loss")]


def main() -> int:
    from experiments.loose_views import loose_fits
    from experiments.pair_sets import initializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import normalize_pair
    from mmpartial.scores import iou
    from mmpartial.view_choice import choose, feature_agreement, vertex_features
    from mmpartial.viz import render_masks

    wanted = dict((r["name"], what) for r, what in chosen())
    panels = []
    for name, kind, ck, partial, full, gt in vf.pairs("loso"):
        if name not in wanted:
            continue
        mass = lumped_mass(full.V, full.F)
        lf = loose_fits(partial, full)
        p_n, f_n, _ = normalize_pair(partial, full)
        agreement = feature_agreement(lf.fits, p_n, f_n, *vertex_features(initializer(ck), partial, full),
                                      lf.config.normal_weight)
        fit_r, feat_r = lf.regions[0], lf.regions[choose([m.score for m in lf.fits], agreement)]
        panels += [(partial.V, partial.F, None, f"{name} ({wanted[name]})"), (full.V, full.F, gt, "ground truth"),
                   (full.V, full.F, fit_r, f"fit's camera, IoU {iou(fit_r, gt, mass):.3f}"),
                   (full.V, full.F, feat_r, f"fit + features, IoU {iou(feat_r, gt, mass):.3f}")]
        print(json.dumps({"name": name, "what": wanted[name], "fit": iou(fit_r, gt, mass),
                          "fit+cos": iou(feat_r, gt, mass)}), flush=True)
    render_masks(PNG, panels, ncols=4, title="a loose single view's camera: the fit's, or the fit's and the "
                                             "network's features' together (leave-one-subject-out test pairs)")
    print(PNG)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
