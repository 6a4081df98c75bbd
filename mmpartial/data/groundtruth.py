"""Ground-truth regions on the full shape, from a partial-to-full correspondence.

The correspondence sends every partial vertex to a point ``X_i`` on the full surface (SHREC'16:
barycentric coordinates in a full triangle; pair format: a full vertex). Connecting these points
with the partial shape's triangles gives the *image* of the partial shape on the full shape, a
triangle soup lying on (chords of) the full surface. A full vertex ``v`` is in the ground-truth
region when it lies on that image:

1. ``p`` = closest point of ``v`` on the image (exact point-triangle distances over the
   ``n_candidates`` image triangles whose centroids are nearest to ``v``);
2. ``|v - p| <= tau * h`` with ``h`` = max(mean full edge length at ``v``, mean edge length of
   the image triangle), ``tau = 0.5``: vertices inside sit at chord distance, far below ``h``;
   another sheet of the surface (the far side of a tail, a touching limb) is further away;
3. if ``p`` lies on a *boundary* edge or corner of the image, ``v`` is beyond the mapped partial
   boundary unless its offset in the full tangent plane is below ``tol_t`` (0.1) times the full
   edge length at ``v``, so the mask boundary lies where the partial's boundary maps, to the full
   shape's resolution.

Every full vertex is tested against the whole image surface, not only against the ground-truth
points, so the region has no holes caused by sampling density. A normal-agreement test is *not*
used: SHREC'16 ``david.off`` and ``michael.off`` have patches of inconsistently oriented faces
(89 and 94 edges traversed twice in the same direction) and the hands' fine detail has vertex
normals that disagree with neighbouring faces, so such a test removed valid vertices.

Clean-up afterwards (both counted in :class:`RegionInfo`): complement components that no mapped
partial boundary point touches (a real cut always leaves a partial boundary loop around the
removed part) and smaller than ``max_hole_frac`` of the full area are filled, and so are
complement components of at most ``max_pocket_vertices`` (4) vertices anywhere (single outside
vertices enclosed by mask vertices where the mask boundary zig-zags along the cut); mask components
smaller than ``min_island_frac`` of the region are dropped. On the 120 SHREC'16 cuts this changes
a few single vertices (numbers in docs/data.md).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ..graph import adjacency, components, dilate, touching
from ..mesh import Mesh, edge_face_counts
from ..operators import face_areas, lumped_mass, vertex_normals

TAU = 0.5
TOL_T = 0.1
MAX_HOLE_FRAC = 0.01
MAX_POCKET_VERTICES = 4
MIN_ISLAND_FRAC = 0.002


def _dot(a, b):
    return np.einsum("ij,ij->i", a, b)


def closest_points_on_triangles(P, A, B, C):
    """Closest points of ``P[i]`` on triangles ``(A[i], B[i], C[i])`` (all (k, 3)).

    Returns ``(Q, W)``: Q (k, 3) closest points and W (k, 3) their barycentric weights, with
    exact zeros when the point lies on an edge (one zero) or a corner (two zeros). Degenerate
    triangles are handled (nearest corner / edge).
    """
    ab, ac, ap = B - A, C - A, P - A
    d1, d2 = _dot(ab, ap), _dot(ac, ap)
    bp = P - B
    d3, d4 = _dot(ab, bp), _dot(ac, bp)
    cp = P - C
    d5, d6 = _dot(ab, cp), _dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    k = P.shape[0]
    W = np.empty((k, 3))
    with np.errstate(divide="ignore", invalid="ignore"):
        den = va + vb + vc
        v, w = vb / den, vc / den
        W[:] = np.stack([1 - v - w, v, w], 1)
        # Ericson's region tests, first match wins: assign in reverse order so earlier ones override
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        m = (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0)
        W[m] = np.stack([np.zeros(m.sum()), 1 - t[m], t[m]], 1)
        t = d2 / (d2 - d6)
        m = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
        W[m] = np.stack([1 - t[m], np.zeros(m.sum()), t[m]], 1)
        m = (d6 >= 0) & (d5 <= d6)
        W[m] = (0.0, 0.0, 1.0)
        t = d1 / (d1 - d3)
        m = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
        W[m] = np.stack([1 - t[m], t[m], np.zeros(m.sum())], 1)
        m = (d3 >= 0) & (d4 <= d3)
        W[m] = (0.0, 1.0, 0.0)
        m = (d1 <= 0) & (d2 <= 0)
        W[m] = (1.0, 0.0, 0.0)
    bad = ~np.isfinite(W).all(axis=1)
    if bad.any():  # degenerate triangle that no region test caught: take its nearest corner
        corners = np.stack([A[bad], B[bad], C[bad]], 1)
        near = np.argmin(np.linalg.norm(corners - P[bad, None], axis=2), axis=1)
        W[bad] = np.eye(3)[near]
    Q = W[:, :1] * A + W[:, 1:2] * B + W[:, 2:] * C
    return Q, W


@dataclass
class SurfacePoints:
    """Closest points of query points on a mesh: face (k,), weights (k, 3), distance (k,), point (k, 3)."""

    face: np.ndarray
    weights: np.ndarray
    distance: np.ndarray
    point: np.ndarray


def closest_points_on_mesh(points, V, F, n_candidates: int = 12) -> SurfacePoints:
    """Closest points of ``points`` (k, 3) on the triangle mesh (V, F).

    Exact point-triangle distances over the ``n_candidates`` triangles with the nearest
    centroids; exact for points near the surface (what ground truth needs), approximate far away.
    """
    points = np.asarray(points, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    cent = V[F].mean(axis=1)
    kk = min(n_candidates, F.shape[0])
    _, cand = cKDTree(cent).query(points, k=kk)
    cand = cand.reshape(points.shape[0], kk)
    P = np.repeat(points, kk, axis=0)
    tri = V[F[cand.ravel()]]
    Q, W = closest_points_on_triangles(P, tri[:, 0], tri[:, 1], tri[:, 2])
    d = np.linalg.norm(P - Q, axis=1).reshape(-1, kk)
    best = np.argmin(d, axis=1)
    rows = np.arange(points.shape[0])
    flat = rows * kk + best
    return SurfacePoints(face=cand[rows, best], weights=W[flat], distance=d[rows, best], point=Q[flat])


def points_from_barycentric(V, F, tri, weights) -> np.ndarray:
    """(k, 3) points ``sum_j weights[:, j] * V[F[tri, j]]``."""
    return np.einsum("kj,kjd->kd", weights, V[F[tri]])


def _mean_edge_length_per_vertex(V, F) -> np.ndarray:
    edges, _ = edge_face_counts(F)
    length = np.linalg.norm(V[edges[:, 0]] - V[edges[:, 1]], axis=1)
    n = V.shape[0]
    tot = np.bincount(edges.ravel(), weights=np.repeat(length, 2), minlength=n)
    cnt = np.bincount(edges.ravel(), minlength=n)
    return np.divide(tot, cnt, out=np.full(n, length.mean()), where=cnt > 0)


_FULL_CACHE: dict = {}


def _full_arrays(V, F) -> dict:
    """Per-full-shape arrays reused across the samples of a class (keyed by array identity)."""
    key = (id(V), id(F))
    hit = _FULL_CACHE.get(key)
    if hit is not None and hit["V"] is V and hit["F"] is F:
        return hit
    if len(_FULL_CACHE) >= 16:
        _FULL_CACHE.pop(next(iter(_FULL_CACHE)))
    edges, counts = edge_face_counts(F)
    own = np.zeros(V.shape[0], bool)
    own[edges[counts == 1].ravel()] = True
    length = np.linalg.norm(V[edges[:, 0]] - V[edges[:, 1]], axis=1)
    arr = {"V": V, "F": F, "h": _mean_edge_length_per_vertex(V, F), "N": vertex_normals(V, F),
           "mass": lumped_mass(V, F), "A": adjacency(F, V.shape[0]), "tree": cKDTree(V),
           "own_boundary": own, "h_median": float(np.median(length))}
    _FULL_CACHE[key] = arr
    return arr




@dataclass
class RegionInfo:
    """Diagnostics of :func:`region_from_image`.

    Attributes:
        distance: (n_full,) distance of each full vertex to the image of the partial.
        image_area: area of the image triangle soup.
        holes_filled: complement components filled as sampling holes (no partial boundary near).
        pockets_filled: complement components of at most ``max_pocket_vertices`` vertices filled
            although a mapped partial boundary point is near (zig-zag of the cut).
        islands_removed: small mask components dropped.
    """

    distance: np.ndarray
    image_area: float
    holes_filled: int = 0
    pockets_filled: int = 0
    islands_removed: int = 0
    tests: dict = field(default_factory=dict)
    boundary_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))


def image_boundary(Fp: np.ndarray, n_partial: int):
    """Boundary edges (e, 2) sorted and boundary vertices (n_partial,) bool of the partial faces."""
    edges, counts = edge_face_counts(Fp)
    bedges = edges[counts == 1]
    bverts = np.zeros(n_partial, bool)
    bverts[bedges.ravel()] = True
    return bedges, bverts


def region_from_image(
    full: Mesh,
    X: np.ndarray,
    Fp: np.ndarray,
    tau: float = TAU,
    tol_t: float = TOL_T,
    max_hole_frac: float = MAX_HOLE_FRAC,
    min_island_frac: float = MIN_ISLAND_FRAC,
    n_candidates: int = 16,
    max_pocket_vertices: int = MAX_POCKET_VERTICES,
    return_info: bool = False,
):
    """Ground-truth region on ``full`` from the image of a partial shape (see module docstring).

    Args:
        full: the full shape (n_full vertices).
        X: (n_partial, 3) points on the full surface where the partial vertices map.
        Fp: (m_partial, 3) partial faces (only faces whose three vertices are matched).

    Returns:
        (n_full,) bool mask, and a :class:`RegionInfo` when ``return_info``.
    """
    V, F = full.V, full.F
    n = V.shape[0]
    X = np.asarray(X, dtype=np.float64)
    Fp = np.asarray(Fp, dtype=np.int64)
    if Fp.shape[0] == 0:
        mask = np.zeros(n, bool)
        info = RegionInfo(distance=np.full(n, np.inf), image_area=0.0)
        return (mask, info) if return_info else mask
    sp_ = closest_points_on_mesh(V, X, Fp, n_candidates=n_candidates)
    tri = X[Fp[sp_.face]]
    elen = np.linalg.norm(tri - tri[:, [1, 2, 0]], axis=2).mean(axis=1)
    fa = _full_arrays(V, F)
    h_full = fa["h"]
    h = np.maximum(h_full, elen)
    N = fa["N"]
    near = sp_.distance <= tau * h

    # closest point on a boundary edge / vertex of the image?
    bedges, bverts = image_boundary(Fp, X.shape[0])
    zero = sp_.weights == 0
    nz = zero.sum(axis=1)
    corners = Fp[sp_.face]
    on_boundary = np.zeros(n, bool)
    one = np.flatnonzero(nz == 1)
    if one.size:
        c = np.argmax(zero[one], axis=1)  # the corner opposite the edge
        a = corners[one, (c + 1) % 3]
        b = corners[one, (c + 2) % 3]
        key = np.minimum(a, b) * X.shape[0] + np.maximum(a, b)
        bkey = bedges[:, 0] * X.shape[0] + bedges[:, 1]
        on_boundary[one] = np.isin(key, bkey)
    two = np.flatnonzero(nz == 2)
    if two.size:
        c = np.argmax(~zero[two], axis=1)
        on_boundary[two] = bverts[corners[two, c]]
    off = V - sp_.point
    tang = off - _dot(off, N)[:, None] * N
    beyond = on_boundary & (np.linalg.norm(tang, axis=1) > tol_t * h_full)
    mask = near & ~beyond

    bpts = X[np.flatnonzero(bverts)]
    mask, holes, pockets, islands = clean_region(V, F, mask, bpts, max_hole_frac, min_island_frac,
                                                 max_pocket_vertices)
    if not return_info:
        return mask
    info = RegionInfo(distance=sp_.distance, image_area=float(face_areas(X, Fp).sum()),
                      holes_filled=holes, pockets_filled=pockets, islands_removed=islands, boundary_points=bpts,
                      tests={"near": near, "beyond": beyond, "h": h})
    return mask, info


def clean_region(V, F, mask, boundary_points, max_hole_frac: float = MAX_HOLE_FRAC,
                 min_island_frac: float = MIN_ISLAND_FRAC, max_pocket_vertices: int = MAX_POCKET_VERTICES):
    """Fill sampling holes and drop islands of a region (see the module docstring).

    Args:
        V, F: the full shape; mask: (n,) bool region; boundary_points: (b, 3) mapped partial
            boundary points (a complement component near one is a real cut and is kept unless it
            has at most ``max_pocket_vertices`` vertices).

    Returns:
        ``(mask, holes_filled, pockets_filled, islands_removed)`` (a new mask); holes are the
        untouched components, pockets the small touched ones.
    """
    n = V.shape[0]
    mask = np.array(mask, bool)
    fa = _full_arrays(V, F)
    mass, A = fa["mass"], fa["A"]
    islands = 0
    lab = components(A, mask)
    if mask.any():
        area = np.bincount(lab[mask], weights=mass[mask])
        small = np.flatnonzero(area < min_island_frac * area.sum())
        islands = small.size
        mask[np.isin(lab, small) & mask] = False
    holes = pockets = 0
    lab = components(A, ~mask)
    if (~mask).any():
        touched = np.zeros(lab.max() + 1, bool)
        if len(boundary_points):
            _, nv = fa["tree"].query(boundary_points, k=1)
            ring = np.zeros(n, bool)
            ring[nv] = True
            ring = dilate(ring, A, 1)
            touched[np.unique(lab[ring & ~mask])] = True
        area = np.bincount(lab[~mask], weights=mass[~mask], minlength=touched.size)
        size = np.bincount(lab[~mask], minlength=touched.size)
        hole = ~touched & (area < max_hole_frac * mass.sum())
        pocket = ~hole & (size <= max_pocket_vertices)
        holes, pockets = int(hole.sum()), int(pocket.sum())
        mask[np.isin(lab, np.flatnonzero(hole | pocket)) & ~mask] = True
    return mask, holes, pockets, islands


def matched_faces(Fp: np.ndarray, matched: np.ndarray) -> np.ndarray:
    """Partial faces whose three vertices are all matched."""
    return Fp[np.asarray(matched, bool)[Fp].all(axis=1)]


def region_from_barycentric(full: Mesh, partial_F, tri, weights, file_F=None, **kwargs):
    """Region from a SHREC'16-style map: partial vertex i -> point in full triangle ``tri[i]``
    (0-based) with barycentric ``weights[i]`` (3,). ``file_F``: the faces ``tri`` indexes, if not
    ``full.F`` (validation may have removed faces). Returns what :func:`region_from_image` does."""
    X = points_from_barycentric(full.V, full.F if file_F is None else file_F, tri, weights)
    return region_from_image(full, X, partial_F, **kwargs)


def region_from_vertex_map(full: Mesh, partial_F, corr, **kwargs):
    """Region from a vertex map: partial vertex i -> full vertex ``corr[i]`` (-1 = no match);
    only partial faces with three matched vertices form the image."""
    corr = np.asarray(corr, dtype=np.int64)
    X = np.zeros((corr.shape[0], 3))
    ok = corr >= 0
    X[ok] = full.V[corr[ok]]
    return region_from_image(full, X, matched_faces(np.asarray(partial_F), ok), **kwargs)


def corr_from_barycentric(full_F, tri, weights) -> np.ndarray:
    """(k,) int64: the full vertex of largest barycentric weight in each triangle."""
    return np.asarray(full_F)[tri, np.argmax(weights, axis=1)].astype(np.int64)


def mask_boundary_vertices(F, mask) -> np.ndarray:
    """(n,) bool: mask vertices with a neighbour outside the mask."""
    mask = np.asarray(mask, bool)
    return mask & touching(~mask, adjacency(F, mask.shape[0]))


def _sample_segments(A, B, step: float) -> np.ndarray:
    """Points along segments A[i]-B[i] (k, 3), ends included, at most ``step`` apart."""
    n = np.maximum(1, np.ceil(np.linalg.norm(B - A, axis=1) / step).astype(int))
    seg = np.repeat(np.arange(A.shape[0]), n + 1)
    t = np.concatenate([np.linspace(0, 1, m + 1) for m in n])
    return A[seg] + t[:, None] * (B[seg] - A[seg])


def boundary_agreement(full: Mesh, mask, X, Fp) -> dict:
    """How well the mask's boundary follows the mapped partial boundary.

    ``forward``: distance of each mapped partial boundary point (the image's boundary edges
    sampled every ``h / 4``) to the nearest mask-boundary vertex (a mask vertex with a neighbour
    outside the mask, or on the full shape's own boundary); ``backward``: distance of each
    mask-boundary vertex not on the full shape's own boundary to the nearest such point. Both in
    units of the full shape's median edge length ``h``. Returns medians, 95th percentiles and
    maxima (``nan`` when there is no boundary).
    """
    V, F = full.V, full.F
    mask = np.asarray(mask, bool)
    fa = _full_arrays(V, F)
    h, own_boundary = fa["h_median"], fa["own_boundary"]
    # the partial boundary may also map onto the full shape's own boundary (SHREC'16 cat and dog
    # have open eyes), so mask vertices there count as mask boundary for the forward distance
    mb_cut = mask_boundary_vertices(F, mask)
    mb = np.flatnonzero(mb_cut | (mask & own_boundary))
    bedges, _ = image_boundary(np.asarray(Fp), X.shape[0])
    pts = _sample_segments(X[bedges[:, 0]], X[bedges[:, 1]], 0.25 * h) if bedges.size else np.zeros((0, 3))
    out = {"h": h}
    for key, src, dst in (("forward", pts, V[mb]), ("backward", V[mb_cut & ~own_boundary], pts)):
        if src.shape[0] == 0 or dst.shape[0] == 0:
            out.update({f"{key}_median": float("nan"), f"{key}_p95": float("nan"), f"{key}_max": float("nan")})
            continue
        d, _ = cKDTree(dst).query(src)
        d = d / h
        out.update({f"{key}_median": float(np.median(d)), f"{key}_p95": float(np.percentile(d, 95)),
                    f"{key}_max": float(d.max())})
    return out
