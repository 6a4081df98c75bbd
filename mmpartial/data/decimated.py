"""Decimated variants of samples for the robustness study (50 %, 25 %, 10 % of the vertices).

Both shapes are re-sampled with quadric edge collapse (:func:`mmpartial.decimate.decimate`). The
ground truth is transferred through the surface projection maps of
:class:`mmpartial.decimate.Decimation`:

* the full-shape region: ``Decimation.mask_to_coarse`` (each coarse vertex takes the
  barycentric average of the fine mask where it projects, thresholded at 0.5), so the region's
  area fraction is preserved up to the coarse resolution (tested);
* the correspondence: each coarse partial vertex -> its closest point on the fine partial ->
  the fine partial's matched full points (barycentric average of their positions on the fine full
  shape) -> the coarse full vertex nearest to that point's projection on the coarse full shape.

Full shapes shared between samples are decimated once.
"""
from __future__ import annotations

import numpy as np

from ..decimate import decimate, project
from . import Sample


def _decimate_full(full, fraction, cache: dict):
    key = id(full)
    if key not in cache:
        cache[key] = decimate(full, fraction=fraction)
    return cache[key]


def decimated_sample(sample: Sample, fraction: float, _cache: dict | None = None) -> Sample:
    """``sample`` with both shapes decimated to ``fraction`` (0, 1] of their vertices.

    Returns a new :class:`Sample` named ``<name>_dec<percent>``; ground truth as in the module
    docstring. ``fraction >= 1`` returns the sample's meshes unchanged.
    """
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must be in (0, 1], got {fraction}")
    cache = {} if _cache is None else _cache
    dfull = _decimate_full(sample.full, fraction, cache)
    dpart = decimate(sample.partial, fraction=fraction)
    gt_full = dfull.mask_to_coarse(sample.gt_full)
    sym = None if sample.gt_full_sym is None else dfull.mask_to_coarse(sample.gt_full_sym)
    # correspondence: coarse partial vertex -> fine partial surface point -> full point
    to_fine = dpart.to_fine
    ok_fine = sample.corr >= 0
    Pfull = np.where(ok_fine[:, None], sample.full.V[np.maximum(sample.corr, 0)], 0.0)
    corner_ok = ok_fine[to_fine.target_F[to_fine.faces]]
    w = to_fine.weights * corner_ok
    wsum = w.sum(axis=1)
    matched = wsum > 0
    pts = (w[:, :, None] * Pfull[to_fine.target_F[to_fine.faces]]).sum(axis=1) / np.maximum(wsum, 1e-300)[:, None]
    corr = np.full(dpart.coarse.n_vertices, -1, np.int64)
    if matched.any():
        corr[matched] = project(pts[matched], dfull.coarse.V, dfull.coarse.F).nearest_vertex
    gt_partial = to_fine.transfer_mask(sample.gt_partial) & matched
    pct = int(round(100 * fraction))
    return Sample(
        name=f"{sample.name}_dec{pct}", cls=sample.cls, partial=dpart.coarse, full=dfull.coarse,
        gt_full=gt_full, gt_partial=gt_partial, corr=np.where(gt_partial, corr, -1),
        gt_full_sym=sym, fold=sample.fold,
    )


def decimated_samples(samples, fraction: float) -> list[Sample]:
    """:func:`decimated_sample` for each sample; shared full shapes are decimated once."""
    cache: dict = {}
    return [decimated_sample(s, fraction, cache) for s in samples]
