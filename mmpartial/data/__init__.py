"""Data sets for partial matching: SHREC'16 CUTS, a generic pair format, a synthetic benchmark.

Every loader returns :class:`Sample` objects, so every evaluation runs on any of them. See
``docs/data.md`` for the ground-truth definition and the protocol.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..mesh import Mesh


@dataclass
class Sample:
    """A partial shape, the full shape it is a part of, and the ground truth.

    Attributes:
        name: e.g. ``"cuts_dog_shape_12"`` (synthetic: ``"syn_<class>_<i>"``).
        cls: class label, e.g. ``"dog"``.
        partial: the partial shape (n_partial vertices).
        full: the full shape (n_full vertices); shared between samples of a class.
        gt_full: (n_full,) bool, the ground-truth region on the full shape (the mask to predict).
        gt_partial: (n_partial,) bool, partial vertices that have a match (all True for SHREC cuts).
        corr: (n_partial,) int64, full vertex matched to each partial vertex, -1 = none.
        gt_full_sym: (n_full,) bool region of the left-right symmetric ground truth, if any.
        fold: SHREC'16 3-fold protocol fold (see :mod:`mmpartial.data.folds`), if any.
        meta: how the sample was made, if known (e.g. the partiality engine's kind and motion).
    """

    name: str
    cls: str
    partial: Mesh
    full: Mesh
    gt_full: np.ndarray
    gt_partial: np.ndarray
    corr: np.ndarray
    gt_full_sym: np.ndarray | None = None
    fold: int | None = None
    meta: dict | None = None

    def __post_init__(self):
        n_full, n_part = self.full.n_vertices, self.partial.n_vertices
        self.gt_full = _check_mask(self.gt_full, n_full, f"{self.name}: gt_full")
        self.gt_partial = _check_mask(self.gt_partial, n_part, f"{self.name}: gt_partial")
        if self.gt_full_sym is not None:
            self.gt_full_sym = _check_mask(self.gt_full_sym, n_full, f"{self.name}: gt_full_sym")
        corr = np.asarray(self.corr)
        if corr.shape != (n_part,):
            raise ValueError(f"{self.name}: corr has shape {corr.shape}, expected ({n_part},)")
        corr = corr.astype(np.int64, copy=False)
        bad = np.flatnonzero((corr < -1) | (corr >= n_full))
        if bad.size:
            raise ValueError(f"{self.name}: corr[{bad[0]}] = {corr[bad[0]]} is not a full vertex in [-1, {n_full - 1}]")
        self.corr = corr

    def __repr__(self) -> str:  # the arrays would drown a log line or a test failure
        sym = "" if self.gt_full_sym is None else ", sym"
        return (f"Sample({self.name!r}, cls={self.cls!r}, partial={self.partial.n_vertices}V, "
                f"full={self.full.n_vertices}V, region={int(self.gt_full.sum())}V{sym}, fold={self.fold})")

    def bundles(self, cache=None, **kwargs):
        """``(partial, full)`` :class:`~mmpartial.cache.OperatorBundle` s of the two shapes
        (``cache``: an OperatorCache or folder for the spectra; kwargs go to ``operator_bundle``)."""
        from ..cache import operator_bundle

        return operator_bundle(self.partial, cache=cache, **kwargs), operator_bundle(self.full, cache=cache, **kwargs)


def _check_mask(mask, n: int, what: str) -> np.ndarray:
    mask = np.asarray(mask)
    if mask.shape != (n,):
        raise ValueError(f"{what} has shape {mask.shape}, expected ({n},)")
    return mask.astype(bool, copy=False)


__all__ = ["Sample"]
