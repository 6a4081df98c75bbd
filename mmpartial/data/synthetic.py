"""A synthetic partial-matching benchmark, generated on the fly and deterministic from a seed.

How a benchmark is made (:func:`make_benchmark`):

1. **Classes.** Each class is a skeleton of capsule bones (torso, limbs of two bones each, head,
   tail) from one of the templates in :data:`TEMPLATES` (quadruped, biped, star, hexapod,
   snake, tripod), with bone lengths and radii jittered by ``rng(seed, class)``. The surface is
   the zero level set of a smooth union (soft minimum) of the bones' distance functions,
   extracted by *surface nets* on a regular grid whose cell size is chosen so that the full shape
   has about ``n_vertices`` vertices; the full shape is that mesh, in the rest pose. Where the
   grid meets an ambiguous saddle (non-manifold edge, pinched vertex) the grid is shifted by a
   sub-cell offset and the surface extracted again, so full shapes are closed genus-0 manifolds.
2. **Poses.** Every pose bends each limb at its root (near the torso surface) and middle joint by
   random angles (up to 0.5 rad), applied with linear blend skinning (smooth weights from the
   distances to the bones): a non-rigid, near-isometric deformation of the full mesh (total area
   within 1-2 %, 90 % of the triangles within about -20 %/+20 % of their rest area).
3. **Partials.** The posed full shape is cut by a random plane (the kept side holds between
   ``keep`` = 30 % and 70 % of the vertices) with exact triangle splitting, the largest
   connected piece is kept, re-meshed by quadric decimation to 60-90 % of its vertices (the cut
   border preserved; redone at a slightly smaller fraction if it leaves a non-manifold edge), and
   its vertices and faces are randomly permuted, so that neither vertex
   order nor sampling gives the correspondence away.
4. **Ground truth.** ``gt_full`` is exact: the rest-pose full vertices that lie on the kept side
   of the plane in the posed shape and in the kept piece. ``corr``: each partial vertex's closest
   point on the posed full surface, then that triangle's vertex of largest barycentric weight
   (the posed and rest full meshes share faces, so the same triangle is the answer on the rest
   shape). ``gt_partial`` is all True.

Samples are named ``syn_<class>_<i>`` (i counts the class's partials) and ``fold = i % 3``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..graph import adjacency, components
from ..mesh import Mesh, edge_face_counts
from . import Sample
from .groundtruth import closest_points_on_mesh, corr_from_barycentric

# per template: torso segment, then limbs (attach t along torso in [0,1], direction, length factor)
TEMPLATES = {
    "quadruped": {"torso": ((-0.6, 0, 0), (0.6, 0, 0), 0.28),
                  "limbs": [(0.1, (0, 0.3, -1), 0.9), (0.1, (0, -0.3, -1), 0.9), (0.9, (0, 0.3, -1), 0.9),
                            (0.9, (0, -0.3, -1), 0.9), (1.0, (1, 0, 0.8), 0.55), (0.0, (-1, 0, 0.4), 0.7)]},
    "biped": {"torso": ((0, 0, -0.4), (0, 0, 0.5), 0.27),
              "limbs": [(0.0, (0, 0.3, -1), 1.1), (0.0, (0, -0.3, -1), 1.1), (0.9, (0, 1, -0.2), 0.9),
                        (0.9, (0, -1, -0.2), 0.9), (1.0, (0, 0, 1), 0.45)]},
    "star": {"torso": ((0, 0, -0.05), (0, 0, 0.05), 0.35),
             "limbs": [(0.5, (np.cos(a), np.sin(a), 0.15), 0.9) for a in np.linspace(0, 2 * np.pi, 6)[:5]]},
    "hexapod": {"torso": ((-0.8, 0, 0), (0.8, 0, 0), 0.22),
                "limbs": [(t, (0, s, -0.6), 0.75) for t in (0.1, 0.5, 0.9) for s in (1, -1)]
                + [(1.0, (1, 0, 0.3), 0.4)]},
    "snake": {"torso": ((-1.0, 0, 0), (1.0, 0, 0), 0.2),
              "limbs": [(1.0, (1, 0, 0.6), 0.5), (0.0, (-1, 0.4, 0), 0.6)]},
    "tripod": {"torso": ((0, 0, 0), (0, 0, 0.7), 0.25),
               "limbs": [(0.0, (np.cos(a), np.sin(a), -0.8), 1.0) for a in (0.3, 2.4, 4.5)]
               + [(1.0, (0, 0, 1), 0.4)]},
}


@dataclass
class Skeleton:
    """Bones as segments: a (b, 3), b_ (b, 3), radius at a and at b (b,), parent bone (-1 = torso
    root) and the joint each bone rotates about (its start point)."""

    a: np.ndarray
    b: np.ndarray
    ra: np.ndarray
    rb: np.ndarray
    parent: np.ndarray


def make_skeleton(template: str, rng) -> Skeleton:
    """Bones of a class: the template's torso and limbs (two bones each), lengths jittered."""
    spec = TEMPLATES[template]
    t0, t1, rt = spec["torso"]
    t0, t1 = np.array(t0, float), np.array(t1, float)
    A, B, RA, RB, P = [t0], [t1], [rt], [rt], [-1]
    for t, d, length in spec["limbs"]:
        d = np.array(d, float)
        d /= np.linalg.norm(d)
        length *= rng.uniform(0.8, 1.25)
        r = rt * rng.uniform(0.35, 0.5)
        root = t0 + t * (t1 - t0) + 0.8 * rt * d  # joint near the torso surface
        mid = root + 0.5 * length * d
        end = root + length * d
        A += [root, mid]
        B += [mid, end]
        RA += [r * 1.15, r]
        RB += [r, r * 0.75]
        P += [0, len(A) - 2]
    return Skeleton(np.array(A), np.array(B), np.array(RA), np.array(RB), np.array(P))


def _segment_distance(X, a, b):
    """(k,) distances of X (k, 3) to segment ab, and the parameter t in [0, 1]."""
    ab = b - a
    t = np.clip((X - a) @ ab / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(X - (a + t[:, None] * ab), axis=1), t


def implicit(X, sk: Skeleton, blend: float = 0.08) -> np.ndarray:
    """Signed function of points X (k, 3): smooth union of tapered capsules (negative inside)."""
    d = np.stack([(lambda dt: dt[0] - (sk.ra[i] + dt[1] * (sk.rb[i] - sk.ra[i])))(_segment_distance(X, sk.a[i], sk.b[i]))
                  for i in range(len(sk.a))], axis=1)
    # soft minimum: -blend * log(sum exp(-d / blend)), stabilised
    m = d.min(axis=1)
    return m - blend * np.log(np.exp(-(d - m[:, None]) / blend).sum(axis=1))


def surface_nets(values: np.ndarray, origin, cell: float):
    """Surface nets of the zero level set of a grid of values (nx, ny, nz), negative inside.

    One vertex per cell with a sign change, at the mean of the crossings on its edges; one quad per
    grid edge with a sign change, joining the four cells around it, split into two triangles
    along the shorter diagonal and oriented outwards. Returns (V, F).
    """
    f = values
    nx, ny, nz = f.shape
    inside = f < 0
    corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    cell_edges = [(a, b) for a in range(8) for b in range(a + 1, 8) if np.abs(corners[a] - corners[b]).sum() == 1]
    cf = np.stack([f[c[0]:nx - 1 + c[0], c[1]:ny - 1 + c[1], c[2]:nz - 1 + c[2]] for c in corners], -1)
    cin = cf < 0
    active = cin.any(-1) & ~cin.all(-1)
    idx = np.argwhere(active)
    vid = -np.ones(active.shape, np.int64)
    vid[tuple(idx.T)] = np.arange(idx.shape[0])
    acc = np.zeros((idx.shape[0], 3))
    cnt = np.zeros(idx.shape[0])
    fa = cf[active]
    for a, b in cell_edges:
        s = (fa[:, a] < 0) != (fa[:, b] < 0)
        t = fa[s, a] / (fa[s, a] - fa[s, b])
        p = corners[a] + t[:, None] * (corners[b] - corners[a])
        acc[s] += p
        cnt[s] += 1
    V = np.asarray(origin) + cell * (idx + acc / cnt[:, None])
    quads = []
    for axis in range(3):
        u, w = [(1, 2), (2, 0), (0, 1)][axis]
        sl0 = [slice(None)] * 3
        sl1 = [slice(None)] * 3
        sl0[axis] = slice(0, f.shape[axis] - 1)
        sl1[axis] = slice(1, f.shape[axis])
        change = inside[tuple(sl0)] != inside[tuple(sl1)]
        e = np.argwhere(change)
        e = e[(e[:, u] >= 1) & (e[:, w] >= 1) & (e[:, u] <= f.shape[u] - 2) & (e[:, w] <= f.shape[w] - 2)]
        e = e[e[:, axis] < f.shape[axis] - 1]

        def cell_at(du, dw):
            c = e.copy()
            c[:, u] -= du
            c[:, w] -= dw
            return vid[tuple(c.T)]

        q = np.stack([cell_at(1, 1), cell_at(0, 1), cell_at(0, 0), cell_at(1, 0)], 1)
        flip = ~inside[tuple(e.T)]  # orient so the normal points from inside to outside
        q[flip] = q[flip][:, ::-1]
        quads.append(q)
    Q = np.concatenate(quads)
    Q = Q[(Q >= 0).all(axis=1)]
    d02 = np.linalg.norm(V[Q[:, 0]] - V[Q[:, 2]], axis=1)
    d13 = np.linalg.norm(V[Q[:, 1]] - V[Q[:, 3]], axis=1)
    s = d02 <= d13
    F = np.concatenate([Q[s][:, [0, 1, 2]], Q[s][:, [0, 2, 3]], Q[~s][:, [0, 1, 3]], Q[~s][:, [1, 2, 3]]])
    return V, F.astype(np.int64)


def _polygonize(sk: Skeleton, cell: float, shift=(0.0, 0.0, 0.0)):
    pad = np.max(np.r_[sk.ra, sk.rb]) + 3 * cell
    lo = np.minimum(sk.a, sk.b).min(axis=0) - pad - np.asarray(shift) * cell
    hi = np.maximum(sk.a, sk.b).max(axis=0) + pad
    n = np.ceil((hi - lo) / cell).astype(int) + 1
    g = np.stack(np.meshgrid(*[lo[i] + cell * np.arange(n[i]) for i in range(3)], indexing="ij"), -1)
    vals = implicit(g.reshape(-1, 3), sk).reshape(tuple(n))
    V, F = surface_nets(vals, lo, cell)
    return _largest_component(V, F)


def is_closed_sphere(V, F) -> bool:
    """True when (V, F) is a closed 2-manifold of genus 0: every edge in exactly two faces, no
    repeated face, Euler characteristic 2 (a pinched vertex or a handle lowers it)."""
    if F.shape[0] == 0:
        return False
    edges, counts = edge_face_counts(F)
    if not (counts == 2).all():
        return False
    if np.unique(np.sort(F, axis=1), axis=0).shape[0] != F.shape[0]:
        return False
    n_used = np.unique(F).size
    return n_used - edges.shape[0] + F.shape[0] == 2


def _largest_component(V, F):
    n = V.shape[0]
    lab = components(adjacency(F, n))
    used = np.bincount(lab[F[:, 0]], minlength=lab.max() + 1)
    keep_lab = np.argmax(used)
    keepv = lab == keep_lab
    F = F[keepv[F[:, 0]]]
    new = -np.ones(n, np.int64)
    new[keepv] = np.arange(keepv.sum())
    return V[keepv], new[F]


def full_shape(sk: Skeleton, n_vertices: int = 2000, tries: int = 12):
    """Rest-pose full mesh with about ``n_vertices`` vertices (surface nets, two passes).

    Surface nets give a non-manifold edge or a pinched vertex where a grid face is ambiguous
    (a saddle of the sampled function, e.g. where two limbs nearly touch); the grid is then
    shifted by a deterministic sub-cell offset and the surface extracted again, up to ``tries``
    times, until :func:`is_closed_sphere` holds (if it never does, the last mesh is returned).
    """
    size = np.linalg.norm(np.maximum(sk.a, sk.b).max(0) - np.minimum(sk.a, sk.b).min(0))
    cell = size / 40
    V, F = _polygonize(sk, cell)
    cell *= np.sqrt(V.shape[0] / n_vertices)
    for k in range(tries):
        shift = ((0.37 * k) % 1, (0.61 * k) % 1, (0.23 * k) % 1)
        V, F = _polygonize(sk, cell * (1 + 0.01 * k), shift)
        if is_closed_sphere(V, F):
            break
    return V, F


def _rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def skin_weights(V, sk: Skeleton) -> np.ndarray:
    """(n, b) linear-blend-skinning weights: softmax of minus the distance to each bone surface."""
    d = np.stack([_segment_distance(V, sk.a[i], sk.b[i])[0] - 0.5 * (sk.ra[i] + sk.rb[i]) for i in range(len(sk.a))], 1)
    tau = 0.5 * float(np.median(sk.rb[1:])) if len(sk.a) > 1 else 0.1
    w = np.exp(-(d - d.min(axis=1, keepdims=True)) / tau)
    return w / w.sum(axis=1, keepdims=True)


def pose(V, sk: Skeleton, weights, rng, max_angle: float = 0.5):
    """A random non-rigid pose of V (n, 3): every limb bone rotates about its joint by up to
    ``max_angle`` radians (children follow parents), blended by linear skinning.
    Returns the posed (n, 3) vertices."""
    nb = len(sk.a)
    R = [np.eye(3)] * nb
    t = [np.zeros(3)] * nb
    for i in range(1, nb):  # parents come before children
        axis = np.cross(sk.b[i] - sk.a[i], rng.normal(size=3))
        Ri = _rotation(axis, rng.uniform(-max_angle, max_angle))
        p = sk.parent[i]
        # world transform: parent's, then rotation about this bone's joint (in rest coordinates)
        Rl, tl = Ri, sk.a[i] - Ri @ sk.a[i]
        R[i] = R[p] @ Rl
        t[i] = R[p] @ tl + t[p]
    out = np.zeros_like(V)
    for i in range(nb):
        out += weights[:, i:i + 1] * (V @ R[i].T + t[i])
    return out


def slice_plane(V, F, normal, offset):
    """The part of mesh (V, F) where ``V @ normal > offset``, with crossing triangles split exactly
    at the plane (cyclic corner order, hence orientation, kept). Returns (V', F'), unreferenced
    vertices removed."""
    s = V @ normal - offset
    pos = s > 0
    npos = pos[F].sum(axis=1)
    keep = [F[npos == 3]]
    edge_key, edge_pts = {}, []
    n = V.shape[0]

    def cut_vertex(i, j):  # arrays of endpoints -> new vertex ids on edge (i, j)
        k = np.minimum(i, j) * n + np.maximum(i, j)
        uniq, inv = np.unique(k, return_inverse=True)
        ids = np.empty(uniq.size, np.int64)
        for m, key in enumerate(uniq.tolist()):
            if key not in edge_key:
                a, b = divmod(key, n)
                t = s[a] / (s[a] - s[b])
                edge_key[key] = n + len(edge_pts)
                edge_pts.append(V[a] + t * (V[b] - V[a]))
            ids[m] = edge_key[key]
        return ids[inv]

    for count in (1, 2):
        T = F[npos == count]
        if T.size == 0:
            continue
        odd = pos[T] if count == 1 else ~pos[T]  # the corner alone on its side
        r = np.argmax(odd, axis=1)
        T = np.stack([T[np.arange(len(T)), (r + k) % 3] for k in range(3)], 1)  # odd corner first
        a, b, c = T[:, 0], T[:, 1], T[:, 2]
        ab, ac = cut_vertex(a, b), cut_vertex(a, c)
        if count == 1:
            keep.append(np.stack([a, ab, ac], 1))
        else:
            keep.append(np.stack([ab, b, c], 1))
            keep.append(np.stack([ab, c, ac], 1))
    Vn = np.concatenate([V, np.array(edge_pts).reshape(-1, 3)])
    Fn = np.concatenate(keep)
    used = np.zeros(Vn.shape[0], bool)
    used[Fn.ravel()] = True
    new = -np.ones(Vn.shape[0], np.int64)
    new[used] = np.arange(used.sum())
    return Vn[used], new[Fn]


def _cut(Vp, F, rng, keep=(0.3, 0.7)):
    """Cut the posed mesh by a random plane; returns (partial V, F, plane normal, offset)."""
    for _ in range(20):
        nrm = rng.normal(size=3)
        nrm /= np.linalg.norm(nrm)
        off = float(np.quantile(Vp @ nrm, 1 - rng.uniform(*keep)))
        Vs, Fs = slice_plane(Vp, F, nrm, off)
        if Fs.shape[0] == 0:
            continue
        Vs, Fs = _largest_component(Vs, Fs)
        if Vs.shape[0] >= 0.15 * Vp.shape[0]:
            return Vs, Fs, nrm, off
    raise RuntimeError("could not cut a partial shape of a useful size")


def _is_clean_surface(F) -> bool:
    """No edge in more than two faces and no repeated face (a manifold with boundary)."""
    _, counts = edge_face_counts(F)
    return bool((counts <= 2).all()) and np.unique(np.sort(F, axis=1), axis=0).shape[0] == F.shape[0]


def _drop_nonmanifold(V, F):
    """Remove every copy of a repeated face and the faces on edges with more than two faces, then
    keep the largest component (last resort after :func:`_remesh`'s retries)."""
    key = np.sort(F, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    F = F[cnt[inv.ravel()] == 1]
    edges, counts = edge_face_counts(F)
    bad = edges[counts > 2]
    if bad.size:
        n = V.shape[0]
        bkeys = bad[:, 0] * n + bad[:, 1]
        E = np.sort(np.stack([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]], 1), axis=2)
        on_bad = np.isin(E[:, :, 0] * n + E[:, :, 1], bkeys).any(axis=1)
        F = F[~on_bad]
    return _largest_component(V, F)


def _remesh(V, F, fraction, rng, tries: int = 6):
    """Quadric decimation to ``fraction`` of the vertices (border preserved), then a random
    permutation of vertices, faces and each face's corners (cyclic, orientation kept). A result
    with a non-manifold edge or a repeated face is redone at a slightly smaller fraction."""
    import fast_simplification

    for k in range(tries):
        f = fraction * (1 - 0.03 * k)
        Vd, Fd = fast_simplification.simplify(V, F, target_reduction=1.0 - f, preserve_border=True)
        Vd, Fd = _largest_component(np.asarray(Vd, float), np.asarray(Fd, np.int64))
        if _is_clean_surface(Fd):
            break
    else:
        Vd, Fd = _drop_nonmanifold(Vd, Fd)
    perm = rng.permutation(Vd.shape[0])
    inv = np.empty_like(perm)
    inv[perm] = np.arange(perm.size)
    Vd = Vd[perm]
    Fd = inv[Fd][rng.permutation(Fd.shape[0])]
    return Vd, np.roll(Fd, rng.integers(0, 3), axis=1)


def _exact_region(full_F, Vp, nrm, off, corr):
    """Full vertices on the kept side of the plane, in the kept side's components that the partial
    hits (so a cut that splits the shape keeps only the partial's piece)."""
    side = Vp @ nrm > off
    lab = components(adjacency(full_F, Vp.shape[0]), side)
    hit = lab[corr[side[corr]]]
    counts = np.bincount(hit, minlength=max(lab.max() + 1, 1))
    keep_labels = np.flatnonzero(counts >= max(3, 0.01 * corr.size))
    return side & np.isin(lab, keep_labels)


def make_class(name: str, template: str, seed: int, n_vertices: int):
    """(Skeleton, full Mesh) of one class."""
    rng = np.random.default_rng([seed, sorted(TEMPLATES).index(template), 1])
    sk = make_skeleton(template, rng)
    V, F = full_shape(sk, n_vertices)
    return sk, Mesh.from_arrays(V, F, name=f"syn_{name}_full", quiet=True)


def make_benchmark(seed: int = 0, n_classes: int = 3, poses_per_class: int = 2, partials_per_pose: int = 2,
                   n_vertices: int = 2000, remesh=(0.6, 0.9), keep=(0.3, 0.7)) -> list[Sample]:
    """Synthetic benchmark (see module docstring); the same arguments give the same samples.

    Args:
        seed: everything is drawn from ``numpy.random.default_rng`` seeded with it.
        n_classes: 1..6, the first ``n_classes`` of quadruped, biped, star, hexapod, snake, tripod.
        poses_per_class, partials_per_pose: partial shapes per class = their product.
        n_vertices: about how many vertices each full shape has.
        remesh: range of the fraction of vertices the re-meshed partial keeps.
        keep: range of the fraction of the full shape's vertices on the kept side of the cut.

    Returns:
        ``n_classes * poses_per_class * partials_per_pose`` samples, class by class.
    """
    return [s for s, _, _ in make_benchmark_barycentric(seed, n_classes, poses_per_class, partials_per_pose,
                                                        n_vertices, remesh, keep)]


def make_benchmark_barycentric(seed: int = 0, n_classes: int = 3, poses_per_class: int = 2,
                               partials_per_pose: int = 2, n_vertices: int = 2000, remesh=(0.6, 0.9),
                               keep=(0.3, 0.7)) -> list[tuple[Sample, np.ndarray, np.ndarray]]:
    """Like :func:`make_benchmark`, with each sample's barycentric ground truth:
    ``(sample, tri, weights)``, tri (n_partial,) 0-based full faces, weights (n_partial, 3) (the
    SHREC'16 ``baryc_gt`` form, from closest points on the posed full shape)."""
    order = ["quadruped", "biped", "star", "hexapod", "snake", "tripod"]
    if not 1 <= n_classes <= len(order):
        raise ValueError(f"n_classes must be in [1, {len(order)}], got {n_classes}")
    out = []
    for c, template in enumerate(order[:n_classes]):
        sk, full = make_class(template, template, seed, n_vertices)
        W = skin_weights(full.V, sk)
        i = 0
        for p in range(poses_per_class):
            rng = np.random.default_rng([seed, c, p, 2])
            Vp = pose(full.V, sk, W, rng)
            for q in range(partials_per_pose):
                rq = np.random.default_rng([seed, c, p, q, 3])
                Vc, Fc, nrm, off = _cut(Vp, full.F, rq, keep)
                Vd, Fd = _remesh(Vc, Fc, rq.uniform(*remesh), rq)
                partial = Mesh.from_arrays(Vd, Fd, name=f"syn_{template}_{i}", quiet=True)
                sp_ = closest_points_on_mesh(partial.V, Vp, full.F)
                corr = corr_from_barycentric(full.F, sp_.face, sp_.weights)
                gt = _exact_region(full.F, Vp, nrm, off, corr)
                out.append((Sample(name=f"syn_{template}_{i}", cls=template, partial=partial, full=full,
                                   gt_full=gt, gt_partial=np.ones(partial.n_vertices, bool), corr=corr,
                                   fold=i % 3), sp_.face, sp_.weights))
                i += 1
    return out


def summary(samples) -> list[dict]:
    """Per-sample numbers: vertex counts, region fraction, region area / partial area."""
    from ..operators import face_areas, lumped_mass

    rows = []
    for s in samples:
        mf = lumped_mass(s.full.V, s.full.F)
        rows.append({"name": s.name, "cls": s.cls, "n_full": s.full.n_vertices, "n_partial": s.partial.n_vertices,
                     "region_fraction": float(mf[s.gt_full].sum() / mf.sum()),
                     "area_ratio": float(mf[s.gt_full].sum() / face_areas(s.partial.V, s.partial.F).sum())})
    return rows


def main(argv=None) -> int:
    """``python -m mmpartial.data.synthetic [--seed S] [--png PATH]``: generate, time, summarise."""
    import argparse
    import time

    p = argparse.ArgumentParser(prog="python -m mmpartial.data.synthetic", description="synthetic benchmark summary")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-classes", type=int, default=3)
    p.add_argument("--png", default=None, help="write a PNG of partials and full shapes with their regions")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    samples = make_benchmark(seed=args.seed, n_classes=args.n_classes)
    dt = time.perf_counter() - t0
    rows = summary(samples)
    for r in rows:
        print(f"{r['name']:<18} full {r['n_full']:>5} V  partial {r['n_partial']:>5} V  region {r['region_fraction']:.3f}"
              f"  area ratio {r['area_ratio']:.3f}")
    ratios = np.array([r["area_ratio"] for r in rows])
    print(f"{len(rows)} samples in {dt:.2f} s; area ratio median {np.median(ratios):.3f}, "
          f"min {ratios.min():.3f}, max {ratios.max():.3f}")
    if args.png:
        from ..viz import render_masks

        panels = []
        for s in samples[::2]:
            panels.append((s.partial.V, s.partial.F, None, f"{s.name} (partial)"))
            panels.append((s.full.V, s.full.F, s.gt_full, f"{s.cls}: region"))
        render_masks(args.png, panels, ncols=4, elev=20, azim=60,
                     title=f"synthetic benchmark, seed {args.seed}: partial | full shape with region (red)")
        print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(main())
