"""Quadric decimation and transfer of per-vertex data between resolutions.

Decimation is fast-simplification's quadric edge collapse (Garland-Heckbert). Its own collapse map
sends an original vertex to the survivor of a chain of collapses, which can end several edges away,
so transfers here use geometry instead: every vertex of one mesh is projected to its closest point
on the other mesh's surface (trimesh, with an R-tree), and values are interpolated with the
barycentric weights of that point. A mask is transferred as its barycentric average thresholded at
0.5, so a region's area fraction is preserved up to the coarse mesh's resolution.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .mesh import Mesh


@dataclass
class SurfaceMap:
    """Where each vertex of a *source* mesh lies on a *target* mesh.

    Attributes:
        faces: (n_source,) int64 target triangle index.
        weights: (n_source, 3) barycentric weights in that triangle's vertex order.
        distance: (n_source,) distance from the source vertex to the target surface.
        target_F: (m_target, 3) the target's faces.
    """

    faces: np.ndarray
    weights: np.ndarray
    distance: np.ndarray
    target_F: np.ndarray

    @property
    def nearest_vertex(self) -> np.ndarray:
        """(n_source,) the target vertex of largest barycentric weight."""
        corner = np.argmax(self.weights, axis=1)
        return self.target_F[self.faces, corner]

    def interpolate(self, values: np.ndarray) -> np.ndarray:
        """Values per target vertex (n_target, ...) -> values per source vertex."""
        values = np.asarray(values, dtype=np.float64)
        tri = values[self.target_F[self.faces]]  # (n_source, 3, ...)
        w = self.weights.reshape(self.weights.shape + (1,) * (tri.ndim - 2))
        return (tri * w).sum(axis=1)

    def transfer_mask(self, mask: np.ndarray) -> np.ndarray:
        """Boolean mask on the target -> boolean mask on the source (interpolated, >= 0.5)."""
        return self.interpolate(np.asarray(mask, dtype=np.float64)) >= 0.5


def project(source_V: np.ndarray, target_V: np.ndarray, target_F: np.ndarray) -> SurfaceMap:
    """Closest points of ``source_V`` (n, 3) on the surface (target_V, target_F)."""
    import trimesh

    tm = trimesh.Trimesh(target_V, target_F, process=False)
    points, distance, faces = trimesh.proximity.closest_point(tm, source_V)
    faces = np.asarray(faces, dtype=np.int64)
    tri = target_V[target_F[faces]]
    with np.errstate(divide="ignore", invalid="ignore"):  # degenerate triangles: repaired below
        weights = trimesh.triangles.points_to_barycentric(tri, points)
    weights = np.clip(np.nan_to_num(weights, nan=1.0 / 3), 0.0, None)
    weights /= weights.sum(axis=1, keepdims=True)
    return SurfaceMap(faces=faces, weights=weights, distance=np.asarray(distance), target_F=target_F)


@dataclass
class Decimation:
    """A decimated mesh and the maps between it and the original.

    ``to_coarse`` places original vertices on the coarse surface (coarse values -> original
    vertices); ``to_fine`` places coarse vertices on the original surface.
    """

    coarse: Mesh
    to_coarse: SurfaceMap
    to_fine: SurfaceMap

    def mask_to_fine(self, mask_coarse: np.ndarray) -> np.ndarray:
        return self.to_coarse.transfer_mask(mask_coarse)

    def mask_to_coarse(self, mask_fine: np.ndarray) -> np.ndarray:
        return self.to_fine.transfer_mask(mask_fine)


def simplify(mesh: Mesh, n_vertices: int) -> Mesh:
    """The quadric-decimated mesh alone (no maps): ``mesh`` itself when it has at most ``n_vertices``."""
    n, target = mesh.n_vertices, int(n_vertices)
    if target >= n:
        return mesh
    if target < 4:
        raise ValueError(f"cannot decimate to {target} vertices")
    import fast_simplification

    Vd, Fd = fast_simplification.simplify(mesh.V, mesh.F, target_reduction=1.0 - target / n)
    return Mesh.from_arrays(Vd, Fd, name=f"{mesh.name}_dec{target}", quiet=True)


def densify(mesh: Mesh, n_vertices: int) -> Mesh:
    """The same surface with at least ``n_vertices`` vertices: midpoint subdivision (each level splits
    every triangle in four at its edge midpoints, trimesh's ``remesh.subdivide``) until there are
    enough; ``mesh`` itself when it has them already. The vertices of ``mesh`` keep their indices."""
    if mesh.n_vertices >= int(n_vertices):
        return mesh
    import trimesh

    V, F = mesh.V, mesh.F
    while V.shape[0] < int(n_vertices):
        V, F = trimesh.remesh.subdivide(V, F)
    return Mesh.from_arrays(V, F, name=f"{mesh.name}_sub{V.shape[0]}", quiet=True)


def decimate(mesh: Mesh, n_vertices: int | None = None, fraction: float | None = None,
             resample: bool = False) -> Decimation:
    """Quadric-decimate ``mesh`` to about ``n_vertices`` (or ``fraction`` of its vertices), with the
    maps between the two (:func:`simplify` makes the mesh).

    Returns the original mesh unchanged (identity maps) when the target is not smaller; with
    ``resample``, a mesh below the target is :func:`densify` -ed and decimated to it instead (the same
    surface at the target's resolution, with the maps).
    """
    if (n_vertices is None) == (fraction is None):
        raise ValueError("give exactly one of n_vertices or fraction")
    n = mesh.n_vertices
    target = int(round(fraction * n)) if fraction is not None else int(n_vertices)
    if resample and target > n:
        coarse = simplify(densify(mesh, target), target)
        return Decimation(coarse=coarse, to_coarse=project(mesh.V, coarse.V, coarse.F),
                          to_fine=project(coarse.V, mesh.V, mesh.F))
    if target >= n:
        ident = SurfaceMap(
            faces=_any_face_of(mesh), weights=_corner_weights(mesh), distance=np.zeros(n), target_F=mesh.F
        )
        return Decimation(coarse=mesh, to_coarse=ident, to_fine=ident)
    coarse = simplify(mesh, target)
    return Decimation(
        coarse=coarse,
        to_coarse=project(mesh.V, coarse.V, coarse.F),
        to_fine=project(coarse.V, mesh.V, mesh.F),
    )


def _any_face_of(mesh: Mesh) -> np.ndarray:
    face = np.zeros(mesh.n_vertices, dtype=np.int64)
    face[mesh.F.ravel()] = np.repeat(np.arange(mesh.n_faces), 3)
    return face


def _corner_weights(mesh: Mesh) -> np.ndarray:
    face = _any_face_of(mesh)
    w = (mesh.F[face] == np.arange(mesh.n_vertices)[:, None]).astype(np.float64)
    w[w.sum(axis=1) == 0] = 1.0 / 3
    return w
