"""Piecewise-rigid refinement of a rigid view fit: limbs in another pose.

A rigid fit (:func:`mmpartial.views.match_view`) places a partial in the full shape's pose only. A
scan of a body in another pose agrees with the template on its torso and disagrees on every bent
limb. :func:`articulate` starts from the rigid fit and lets pieces of the partial move on their own,
coarse to fine: at each level of ``levels`` the partial is split into that many patches (farthest-point
seeds on its vertices, each vertex to its nearest seed), and each patch runs the view fit's trimmed
point-to-plane ICP (:func:`mmpartial.views._icp`) from the motion its seed had at the level before.
A patch of fewer than ``min_patch`` vertices keeps its parent's motion. The result moves any
partial point by the motion of its nearest finest-level seed (:class:`Articulation`), which is what
:func:`mmpartial.views.fit_region` needs to make the region of the moved partial's image.

Units: as :mod:`mmpartial.views` (both meshes in the same units; the pipeline scales the full shape to
unit area). No smoothness ties neighbouring patches: each piece is a small rigid fit, which is why
the patches grow finer only level by level, each level starting where its parent ended.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .mesh import face_areas
from .views import ViewConfig, ViewMatch, _icp, _oriented, _sample


@dataclass(frozen=True)
class Articulation:
    """Per-patch rigid motions: ``seeds`` (K, 3) patch seeds in partial coordinates, ``rotations``
    (K, 3, 3), ``translations`` (K, 3); ``labels`` (n,) the patch of each vertex of the partial it was
    fitted on; ``score`` its :func:`moved_score` and ``rigid_score`` the rigid fit's, when known."""

    seeds: np.ndarray
    rotations: np.ndarray
    translations: np.ndarray
    labels: np.ndarray
    score: float = float("nan")
    rigid_score: float = float("nan")

    def patch_of(self, V: np.ndarray) -> np.ndarray:
        """(k,) the patch of each point ``V`` (k, 3): its nearest seed."""
        from scipy.spatial import cKDTree

        return cKDTree(self.seeds).query(V)[1]

    def move(self, V: np.ndarray, N: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points ``V`` (k, 3) and normals ``N`` (k, 3) of the partial, each by its patch's motion."""
        c = self.patch_of(V)
        R, t = self.rotations[c], self.translations[c]
        return np.einsum("kij,kj->ki", R, V) + t, np.einsum("kij,kj->ki", R, N)


def farthest_points(V: np.ndarray, k: int) -> np.ndarray:
    """(min(k, n),) indices of ``V`` (n, 3) by farthest-point sampling, starting at the vertex nearest
    the centroid (deterministic)."""
    idx = [int(np.linalg.norm(V - V.mean(axis=0), axis=1).argmin())]
    d = np.linalg.norm(V - V[idx[0]], axis=1)
    for _ in range(min(k, V.shape[0]) - 1):
        idx.append(int(d.argmax()))
        d = np.minimum(d, np.linalg.norm(V - V[idx[-1]], axis=1))
    return np.array(idx)


def articulate(Vp: np.ndarray, Fp: np.ndarray, Vf: np.ndarray, Ff: np.ndarray, match: ViewMatch,
               levels: tuple = (2, 4, 8, 16), iterations: int = 10, min_patch: int = 30,
               config: ViewConfig | None = None, seed: int = 0) -> Articulation:
    """Refine the rigid fit ``match`` of the partial (Vp (n, 3), Fp) to the full shape (Vf, Ff) piece by
    piece (module docstring); ``iterations`` ICP steps a patch, at most ``config.n_points`` of its
    vertices (sampled with ``seed``), ``config.trim`` and ``config.normal_weight`` as the view fit."""
    from scipy.spatial import cKDTree

    from .operators import vertex_normals

    config = config or ViewConfig()
    if not levels or any(int(k) < 1 for k in levels):
        raise ValueError(f"levels must be patch counts >= 1, got {levels}")
    rng = np.random.default_rng(seed)
    w = config.normal_weight * float(np.sqrt(face_areas(Vf, Ff).sum()))
    Nf = vertex_normals(Vf, Ff)
    tree = cKDTree(_oriented(Vf, Nf, w))
    Np = vertex_normals(Vp, Fp)
    n = Vp.shape[0]
    R = np.repeat(match.rotation[None], n, axis=0)     # the motion of each vertex so far
    t = np.repeat(match.translation[None], n, axis=0)
    for k in levels:
        seeds = farthest_points(Vp, int(k))
        labels = cKDTree(Vp[seeds]).query(Vp)[1]
        for c, s in enumerate(seeds):
            idx = np.flatnonzero(labels == c)
            if idx.size < min_patch:
                continue
            sub = idx[_sample(idx.size, config.n_points, rng)]
            Rc, tc = _icp(Vp[sub], Np[sub], tree, Nf, R[s][None], t[s][None], iterations, config.trim, w)
            R[idx], t[idx] = Rc[0], tc[0]
    return Articulation(seeds=Vp[seeds], rotations=R[seeds], translations=t[seeds], labels=labels)


def moved_score(Vp: np.ndarray, Fp: np.ndarray, Vf: np.ndarray, Ff: np.ndarray, match, seen: np.ndarray,
                config: ViewConfig | None = None, seed: int = 0) -> float:
    """The view fit's score of a moved partial: the trimmed mean 6-D distance (positions and weighted
    normals, :func:`mmpartial.views.match_view`) of ``config.n_points`` partial vertices moved by
    ``match`` (a :class:`~mmpartial.views.ViewMatch` or an :class:`Articulation`) to the full shape,
    plus that of the full vertices ``seen`` (m,) bool (e.g. the view from the fitted camera) to them."""
    from scipy.spatial import cKDTree

    from .operators import vertex_normals
    from .views import _score

    config = config or ViewConfig()
    rng = np.random.default_rng(seed)
    w = config.normal_weight * float(np.sqrt(face_areas(Vf, Ff).sum()))
    Nf = vertex_normals(Vf, Ff)
    ip = _sample(Vp.shape[0], config.n_points, rng)
    X = _oriented(*match.move(Vp[ip], vertex_normals(Vp, Fp)[ip]), w)
    idx = np.flatnonzero(seen)
    idx = idx[_sample(idx.size, config.n_points, rng)]
    tree = cKDTree(_oriented(Vf, Nf, w))
    return float(_score(X[None], tree, [_oriented(Vf[idx], Nf[idx], w)], config.trim)[0])
