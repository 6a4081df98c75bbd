"""Which camera for a loosely fitted single view: the rigid fit's score and the network's features together.

The view step (:mod:`mmpartial.views`) places a single-view partial whose rigid fit is loose by the full
shape's view from the fitted camera. Its ``keep`` continued hypotheses (:func:`mmpartial.views.fit_views`)
often hold a far better camera than the one of lowest fit score: a rigid residual cannot tell a body's
front from its back in another pose, nor one arm of a star from the next. The overlap network's
extractor features (trained with an InfoNCE correspondence loss; intrinsic, so blind to a mirror image
but not to a front against a back) can: along a right hypothesis, the partial's vertices land on full
vertices of similar features.

* :func:`vertex_features` ``(initializer, partial, full) -> (feat_p (n_p, W), feat_f (n_f, W))``: the
  network's features on the original vertices, unit-normalised;
* :func:`feature_agreement` ``(fits, partial, full, feat_p, feat_f, normal_weight) -> (h,)``: per
  hypothesis, the area-weighted mean cosine between each partial vertex's feature and that of the
  full vertex its fitted position lands on (:func:`mmpartial.views.image_vertices`, as
  :func:`mmpartial.views.fit_region`);
* :func:`chance_agreement` ``(partial, full, feat_p, feat_f) -> float``: the agreement of a map that lands
  anywhere (the expected cosine with a full vertex drawn by area), the features' floor;
* :func:`choose` ``(scores, agreement) -> int``: the hypothesis of lowest rank sum (fit score rank plus
  agreement rank, ties to the better fit).

Chosen on fresh training-side validation pairs (``experiments/views_features.py``: the rank sum against
the fit's own choice, procedural subjects the shipped model never saw; the rule and its numbers are
in that script and ``reports/eval/nested/views_features.json``). Meshes are the pipeline's normalised
pair (a unit-area full shape); ``fits`` are :class:`mmpartial.views.ViewMatch` es in any order.
"""
from __future__ import annotations

import numpy as np


def vertex_features(initializer, partial, full, prepared=None) -> tuple[np.ndarray, np.ndarray]:
    """(partial (n_p, W), full (n_f, W)): the network's extractor features at its working resolution,
    carried to the original vertices of ``partial`` and ``full`` by the decimation maps, unit rows.
    ``prepared``: (the initializer's prepared pair, its ``features`` output) of this pair, when already
    computed (the pipeline's one network pass); else both are computed here."""
    if prepared is None:
        pair = initializer.prepare(partial, full)
        prepared = pair, initializer.features(pair.tensors)
    pair, (fp, ff, _, _) = prepared
    out = []
    for f, idx, w in ((fp, pair.fine_idx_p, pair.fine_w_p), (ff, pair.fine_idx_f, pair.fine_w_f)):
        x = (np.asarray(f, float)[idx] * w[..., None]).sum(axis=1)
        out.append(x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-12))
    return out[0], out[1]


def feature_agreement(fits, partial, full, feat_p: np.ndarray, feat_f: np.ndarray,
                      normal_weight: float) -> np.ndarray:
    """(len(fits),) the area-weighted mean feature cosine along each fit's map (module docstring);
    ``normal_weight`` in units of sqrt(full area), as :class:`mmpartial.views.ViewConfig`'s."""
    from .operators import lumped_mass
    from .views import image_vertices

    if feat_p.shape[0] != partial.n_vertices or feat_f.shape[0] != full.n_vertices:
        raise ValueError(f"features of {feat_p.shape[0]} / {feat_f.shape[0]} vertices for meshes of "
                         f"{partial.n_vertices} / {full.n_vertices}")
    a = lumped_mass(partial.V, partial.F)
    return np.asarray([float((a * (feat_p * feat_f[j]).sum(axis=1)).sum() / a.sum())
                       for j in image_vertices(partial.V, partial.F, full, fits, normal_weight)])


def chance_agreement(partial, full, feat_p: np.ndarray, feat_f: np.ndarray) -> float:
    """The agreement a map landing anywhere would get: the area-weighted mean over partial vertices of the
    expected cosine with a full vertex drawn by area (``feat_p`` against the area-weighted mean of
    ``feat_f``). Near a map's own agreement, the features cannot tell maps apart (an untrained network's
    features are alike everywhere)."""
    from .operators import lumped_mass

    a_p, a_f = lumped_mass(partial.V, partial.F), lumped_mass(full.V, full.F)
    mean_f = (a_f[:, None] * feat_f).sum(axis=0) / a_f.sum()
    return float((a_p * (feat_p @ mean_f)).sum() / a_p.sum())


def _ranks(values) -> np.ndarray:
    return np.argsort(np.argsort(np.asarray(values), kind="stable"), kind="stable")


def choose(scores, agreement) -> int:
    """Index of the hypothesis of lowest rank sum: fit ``scores`` (h,) ascending plus ``agreement`` (h,)
    descending; ties to the lower fit score."""
    fit = _ranks(scores)
    return int(np.argmin(fit + _ranks(-np.asarray(agreement)) + 1e-3 * fit))
