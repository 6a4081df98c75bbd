"""How well a partial fits a candidate region rigidly: an extrinsic second opinion for the axiomatic search.

The dual-spectra cost is intrinsic: among regions of the partial's area it cannot tell the front half
of a quadruped from its rear half, nor a region from its mirror image, when their spectra agree
(``experiments/proposals_fit.py``: the 10 cheapest proposals hold a region of IoU 0.80, the cheapest is
0.68 on average). Geometry can. :func:`fit_score` moves partial points onto the region's points by a
trimmed point-to-plane ICP (the view step's, :func:`mmpartial.views._icp`) from 24 starts, the
principal frames of both point sets aligned under the 24 proper signed permutations of the axes,
and returns the best start's trimmed two-way distance (partial to region plus region to partial,
positions and weighted normals, :func:`mmpartial.views._score`). Rotations keep handedness and no
scaling is allowed, so the pair must be in the same units (the pipeline's: a unit-area full shape).
A partial in another pose than the full shape fits its true region less closely; the score is meant
for ranking a shortlist of candidates, not as an absolute test. Caveat: where two principal spreads
of a point set are nearly equal its frame is arbitrary about the third axis, the 24 starts can all
be far from the right rotation and the ICP may not recover it (a score too high, never too low).

:class:`RegionFitter` holds the partial's sample and the full shape's normals for many regions;
:func:`fit_rigid` (the motion and its score) and :func:`fit_score` are the one-shot functions on
point sets. Shapes: points (k, 3), normals (k, 3) unit.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

N_POINTS = 300
STEPS = 15


def proper_axis_maps() -> np.ndarray:
    """(24, 3, 3) the signed permutation matrices of determinant +1."""
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            S = np.zeros((3, 3))
            S[range(3), perm] = signs
            if np.linalg.det(S) > 0:
                out.append(S)
    return np.array(out)


def principal_frame(X: np.ndarray) -> np.ndarray:
    """(3, 3) the principal axes of points ``X`` (k, 3) as columns (largest variance first), right-handed."""
    E = np.linalg.eigh(np.cov((X - X.mean(axis=0)).T))[1][:, ::-1].copy()
    E[:, 2] *= np.sign(np.linalg.det(E))
    return E


@dataclass(frozen=True)
class RigidFit:
    """A rigid fit of partial points onto a region: ``rotation`` (3, 3) and ``translation`` (3,) take
    partial coordinates to the full shape's; ``score`` as :func:`fit_score` (inf where either point
    set has fewer than 4 points, and then the identity motion)."""

    rotation: np.ndarray
    translation: np.ndarray
    score: float

    def move(self, V: np.ndarray, N: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Partial points ``V`` (k, 3) and normals ``N`` (k, 3) in the full shape's frame (what
        :func:`mmpartial.views.fit_region` moves a partial with)."""
        return V @ self.rotation.T + self.translation, N @ self.rotation.T


def fit_rigid(P: np.ndarray, NP: np.ndarray, Q: np.ndarray, NQ: np.ndarray, normal_weight: float = 0.1,
              trim: float = 0.8, steps: int = STEPS) -> RigidFit:
    """The best-scoring rigid fit of points ``P`` (k, 3) with normals ``NP`` onto ``Q`` (m, 3) with
    normals ``NQ`` (module docstring; mesh units). ``normal_weight``: the normals' weight beside the
    positions, in the points' units; ``trim``: the share of nearest pairs kept."""
    from scipy.spatial import cKDTree

    from .views import _icp, _moved, _oriented, _score

    if len(P) < 4 or len(Q) < 4:
        return RigidFit(np.eye(3), np.zeros(3), float("inf"))
    R0 = principal_frame(Q)[None] @ proper_axis_maps() @ principal_frame(P).T[None]
    t0 = Q.mean(axis=0)[None] - np.einsum("bij,j->bi", R0, P.mean(axis=0))
    tree = cKDTree(_oriented(Q, NQ, normal_weight))
    R, t = _icp(P, NP, tree, NQ, R0, t0, steps, trim, normal_weight)
    X = _oriented(_moved(P, R, t), _moved(NP, R), normal_weight)
    scores = _score(X, tree, [tree.data] * len(R), trim)
    b = int(np.argmin(scores))
    return RigidFit(R[b], t[b], float(scores[b]))


def fit_score(P: np.ndarray, NP: np.ndarray, Q: np.ndarray, NQ: np.ndarray, normal_weight: float = 0.1,
              trim: float = 0.8, steps: int = STEPS) -> float:
    """The rigid fit score of :func:`fit_rigid` (lower is better; mesh units)."""
    return fit_rigid(P, NP, Q, NQ, normal_weight, trim, steps).score


class RegionFitter:
    """Fit scores of one partial against many regions of one full shape.

    ``partial``, ``full``: :class:`~mmpartial.mesh.Mesh` es in the same units (the refiner's working
    meshes); ``n_points`` vertices of each are sampled (seeded); ``config``: the
    :class:`mmpartial.views.ViewConfig` whose ``normal_weight`` and ``trim`` :func:`fit_score` uses
    (the view step's defaults when None)."""

    def __init__(self, partial, full, n_points: int = N_POINTS, seed: int = 0, config=None):
        from .operators import vertex_normals
        from .views import ViewConfig

        config = config or ViewConfig()
        self.rng = np.random.default_rng(seed)
        self.n_points, self.normal_weight, self.trim = int(n_points), config.normal_weight, config.trim
        ip = self._sample(np.arange(partial.n_vertices))
        self.P, self.NP = partial.V[ip], vertex_normals(partial.V, partial.F)[ip]
        self.V, self.N = full.V, vertex_normals(full.V, full.F)

    def _sample(self, idx: np.ndarray) -> np.ndarray:
        """``n_points`` of the sorted indices ``idx`` (all when fewer), as the view step samples."""
        from .views import _sample

        return idx[_sample(idx.size, self.n_points, self.rng)]

    def fit(self, mask: np.ndarray) -> RigidFit:
        """The rigid fit of the partial onto the full shape's vertices ``mask`` (n,) bool."""
        j = self._sample(np.flatnonzero(mask))
        return fit_rigid(self.P, self.NP, self.V[j], self.N[j], self.normal_weight, self.trim)

    def score(self, mask: np.ndarray) -> float:
        """The fit score of the partial onto the full shape's vertices ``mask`` (n,) bool."""
        return self.fit(mask).score
