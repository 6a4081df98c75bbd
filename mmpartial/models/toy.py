"""Tiny (partial, full) pairs from analytic shapes, with exact ground truth, for tests and benchmarks.

The full shape is an icosphere or a torus; the partial is the part on one side of a random plane
through the shape, re-indexed (so vertex indices differ), randomly rotated. ``gt_full`` is that side.
"""
from __future__ import annotations

import numpy as np

from ..data import Sample
from ..mesh import Mesh
from ..primitives import icosphere, torus


def cut(V: np.ndarray, F: np.ndarray, keep: np.ndarray):
    """Sub-mesh of the faces whose three vertices are kept: (Vp, Fp, vertex ids of Vp in V)."""
    faces = keep[F].all(axis=1)
    used = np.unique(F[faces])
    remap = -np.ones(len(V), np.int64)
    perm = np.random.default_rng(len(used)).permutation(len(used))
    remap[used[perm]] = np.arange(len(used))
    Fp = remap[F[faces]]
    Vp = np.empty((len(used), 3))
    Vp[remap[used]] = V[used]
    ids = np.empty(len(used), np.int64)
    ids[remap[used]] = used
    return Vp, Fp, ids


def toy_samples(n: int = 4, seed: int = 0, subdivisions: int = 3) -> list[Sample]:
    """``n`` samples alternating between a sphere and a torus class; folds ``i % 3``."""
    rng = np.random.default_rng(seed)
    shapes = {"sphere": icosphere(subdivisions), "torus": torus(40, 16)}
    fulls = {c: Mesh.from_arrays(V, F, name=c) for c, (V, F) in shapes.items()}
    out = []
    for i in range(n):
        cls = ("sphere", "torus")[i % 2]
        full = fulls[cls]
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        offset = rng.uniform(-0.3, 0.3)
        side = full.V @ normal > offset
        Vp, Fp, ids = cut(full.V, full.F, side)
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        partial = Mesh.from_arrays(Vp @ q.T, Fp, name=f"toy_{cls}_{i}", quiet=True)
        gt_full = np.zeros(full.n_vertices, bool)
        gt_full[ids] = True
        out.append(Sample(name=f"toy_{cls}_{i}", cls=cls, partial=partial, full=full, gt_full=gt_full,
                          gt_partial=np.ones(partial.n_vertices, bool), corr=ids, fold=i % 3))
    return out
