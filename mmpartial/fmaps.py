"""A standard refinement of the network's output to compare against (issue 8, paper Table 2):
a partial functional map refined by ZoomOut, turned into a region on the full shape.

Pipeline, all at the network's working resolution (the decimated pair of :func:`inference.prepare_pair`):

1. the overlap network's extractor features (trained with an InfoNCE correspondence loss,
   :func:`models.lightning.correspondence_loss`) give a point map: each partial vertex goes to the
   full vertex of nearest feature, among the full vertices the network predicts as overlapping
   (probability >= ``threshold``; all vertices when none are); or, with ``init: anchors``, the
   feature matches that preserve geodesic distances, and every partial vertex mapped from its
   distances to them (:mod:`mmpartial.anchors`);
2. the point map becomes a rectangular functional map between the first ``k_full`` Neumann
   eigenfunctions of the full shape and the partial eigenfunctions whose eigenvalues lie below the
   full shape's ``k_full``-th (a partial shape's spectrum is a slanted diagonal of the full one's,
   Rodola et al. 2017; counting eigenvalues, :func:`partial_k`, includes the boundary term of
   Weyl's law that the plain area ratio misses), and ZoomOut (Melzi et al. 2019) refines it up to
   ``k_full_max`` full eigenfunctions; pyFM (``pyfmaps``) does the iterations;
3. the refined point map sends each partial vertex to a full point; the region is what the ground
   truth rule (:func:`data.groundtruth.region_from_image`) makes of that image. Optionally
   (``max_stretch``) image triangles stretched by map discontinuities are dropped first; on 16
   fold-1/2 shapes a factor 3 lowered the mean IoU from 0.892 to 0.845, so it is off by default.

No ground truth is used anywhere. The result is a mask on the original full vertices.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .mesh import Mesh


INITS = ("features", "anchors")


@dataclass(frozen=True)
class ZoomOutConfig:
    """k_full: full eigenfunctions of the initial map; k_full_max: after ZoomOut (<= the network's
    eigenbasis size); step: full eigenfunctions added per iteration; threshold: network probability
    of the full vertices the initial map may hit; max_stretch: image-triangle filter (see module);
    init: the initial map, "features" (each partial vertex's nearest full feature, step 1) or
    "anchors" (:func:`mmpartial.anchors.anchor_map`: the feature matches that preserve geodesic
    distances, and every vertex mapped from them; ``threshold`` is not used)."""

    k_full: int = 16
    k_full_max: int = 64
    step: int = 4
    threshold: float = 0.5
    max_stretch: float | None = None
    init: str = "features"

    def __post_init__(self):
        if not (1 <= self.k_full <= self.k_full_max) or self.step < 1:
            raise ValueError(f"need 1 <= k_full <= k_full_max and step >= 1, got {self}")
        if self.init not in INITS:
            raise ValueError(f"ZoomOut init must be one of {INITS}, got {self.init!r}")

    def fitted(self, k_basis: int) -> "ZoomOutConfig":
        """These settings with the basis sizes capped at a network's eigenbasis size ``k_basis``."""
        from dataclasses import replace

        k_max = min(self.k_full_max, k_basis)
        return replace(self, k_full=min(self.k_full, k_max), k_full_max=k_max)


@dataclass
class ZoomOutResult:
    """mask (n_full,) bool on the original full shape; corr (n_partial_coarse,) coarse full vertex of
    each coarse partial vertex; C (k_partial, k_full) final functional map (full -> partial basis);
    init_corr: the feature map before ZoomOut; seconds: wall time (features + ZoomOut + region)."""

    mask: np.ndarray
    corr: np.ndarray
    init_corr: np.ndarray
    C: np.ndarray
    seconds: float


def partial_k(k_full: int, evals_f: np.ndarray, evals_p: np.ndarray) -> int:
    """Partial eigenfunctions matching the first ``k_full`` full ones: the number of partial
    eigenvalues up to the full shape's ``k_full``-th (at least 1). By Weyl's law this is about
    ``r k_full`` (r the area ratio) plus a boundary term (a Neumann boundary adds eigenvalues)."""
    return max(1, int(np.searchsorted(np.asarray(evals_p), evals_f[k_full - 1], side="right")))


def feature_map(feat_p: np.ndarray, feat_f: np.ndarray, allowed: np.ndarray | None = None) -> np.ndarray:
    """(n_p,) index of the nearest full feature row (restricted to ``allowed`` (n_f,) bool)."""
    idx = np.arange(feat_f.shape[0]) if allowed is None or not allowed.any() else np.flatnonzero(allowed)
    _, j = cKDTree(feat_f[idx]).query(feat_p, k=1)
    return idx[j]


def zoomout(corr: np.ndarray, evals_f: np.ndarray, evecs_f: np.ndarray, evals_p: np.ndarray,
            evecs_p: np.ndarray, mass_p: np.ndarray, k_full: int, k_full_max: int, step: int):
    """ZoomOut from a point map ``corr`` (n_p,) partial -> full vertex.

    Args:
        evals_f (K_f,), evecs_f (n_f, K_f), evals_p (K_p,), evecs_p (n_p, K_p): Neumann eigenpairs
            (mass-orthonormal vectors), eigenvalues in the same units; mass_p (n_p,): lumped mass of
            the partial; k_full .. k_full_max, step: the full basis schedule (the partial's follows
            by :func:`partial_k`).
    Returns:
        (corr (n_p,), C (k_p, k_f)).
    """
    from pyFM.refine.zoomout import zoomout_iteration
    from pyFM.spectral import FM_to_p2p, p2p_to_FM

    k_full_max = min(k_full_max, evecs_f.shape[1])

    def kp(k):
        return min(partial_k(k, evals_f, evals_p), evecs_p.shape[1])

    k1, k2 = k_full, kp(k_full)
    C = p2p_to_FM(corr, evecs_f[:, :k1], evecs_p[:, :k2], A2=mass_p)
    while k1 < k_full_max:
        n1 = min(k1 + step, k_full_max)
        n2 = kp(n1)
        C = zoomout_iteration(C, evecs_f, evecs_p, step=(n1 - k1, n2 - k2), A2=mass_p, n_jobs=1)
        k1, k2 = n1, n2
    return np.asarray(FM_to_p2p(C, evecs_f, evecs_p, n_jobs=1)), C


def stretch_filter(Fp: np.ndarray, Vp: np.ndarray, X: np.ndarray, max_stretch: float) -> np.ndarray:
    """Faces (m, 3) of ``Fp`` whose image edges (``X``) are at most ``max_stretch`` times their own."""
    e_src = np.linalg.norm(Vp[Fp] - Vp[Fp[:, [1, 2, 0]]], axis=2)
    e_img = np.linalg.norm(X[Fp] - X[Fp[:, [1, 2, 0]]], axis=2)
    return Fp[(e_img <= max_stretch * np.maximum(e_src, 1e-12)).all(axis=1)]


class ZoomOutRefiner:
    """Network features -> ZoomOut point map -> region. ``model``: a checkpoint or an ONNX file
    exported with features (see :mod:`mmpartial.export`); ``initializer``: an existing
    :class:`~mmpartial.inference.Initializer` instead; ``cache``: an
    :class:`~mmpartial.cache.OperatorCache` or None."""

    def __init__(self, model=None, config: ZoomOutConfig | None = None, cache=None, initializer=None):
        from .inference import make_initializer

        self.init = initializer if initializer is not None else make_initializer(model, cache=cache)
        self.cfg = config or ZoomOutConfig()
        if self.cfg.k_full_max > self.init.settings.k:
            raise ValueError(f"k_full_max {self.cfg.k_full_max} exceeds the network's eigenbasis ({self.init.settings.k})")

    def run(self, partial: Mesh, full: Mesh, pair=None, features=None) -> ZoomOutResult:
        """The ZoomOut region of ``partial`` on ``full``. ``pair``: the pair already prepared by the
        initializer (:meth:`~mmpartial.inference.Initializer.prepare`), ``features``: its
        ``features(pair.tensors)``, when the caller has them (the pipeline: one network pass)."""
        from .data.groundtruth import region_from_image
        from .inference import sigmoid

        t0 = time.perf_counter()
        pair = self.init.prepare(partial, full) if pair is None else pair
        dec_f, dec_p = pair.coarse_f, pair.coarse_p
        fp, ff, _, lf = self.init.features(pair.tensors) if features is None else features
        pf = sigmoid(lf)
        t = pair.tensors
        evecs_f, evecs_p = t["evecs_f"].double().numpy(), t["evecs_p"].double().numpy()
        evals_f, evals_p = t["evals_f"].double().numpy(), t["evals_p"].double().numpy()
        mass_p = t["mass_p"].double().numpy()
        c = self.cfg
        if c.init == "anchors":
            from .anchors import anchor_map

            corr0 = anchor_map(dec_p, dec_f, np.asarray(fp), np.asarray(ff)).corr
        else:
            corr0 = feature_map(fp, ff, pf >= c.threshold)
        corr, C = zoomout(corr0, evals_f, evecs_f, evals_p, evecs_p, mass_p, c.k_full, c.k_full_max, c.step)
        X = dec_f.V[corr]
        Fp = dec_p.F if c.max_stretch is None else stretch_filter(dec_p.F, dec_p.V, X, c.max_stretch)
        mask = region_from_image(full, X, Fp)
        return ZoomOutResult(mask=np.asarray(mask, bool), corr=corr, init_corr=corr0, C=C,
                             seconds=time.perf_counter() - t0)
