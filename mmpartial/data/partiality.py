"""The partiality engine: partial shapes with an exact ground truth, made from any full mesh.

A partial shape is a set of faces of a *source* mesh, re-meshed on its own and moved:

1. **faces kept** (:func:`select_faces`), by kind:

   * ``cut``: the side of 1 or 2 random planes (each plane's offset is an area quantile of the face
     centroids, so the kept area is ``cut_keep`` of the shape);
   * ``holes``: ``n_holes`` geodesic disks removed (heat-method distances, potpourri3d), their radii
     set so that the disks hold ``hole_area`` of the area in all (random shares per disk);
   * ``scan``: the faces a virtual pinhole camera sees (trimesh ray casting from the camera to each
     front-facing face centroid: visible when the first hit is that face; grazing faces with
     ``|cos| < scan_grazing`` dropped, as a range scanner drops them);
   * ``mixed``: a cut or a scan (even odds), then holes holding ``mixed_hole_area`` of what is left;

   then the largest edge-connected piece is kept; a draw whose piece holds less than ``min_keep``
   (or more than ``max_keep``) of the area is drawn again (up to ``tries`` times);
2. **re-meshed** by quadric decimation to a random vertex count in ``n_vertices`` (always at least
   5 % fewer vertices than the piece, so connectivity always differs; border kept), vertices,
   faces and corners randomly permuted;
3. **optional noise** along the vertex normals (``noise`` times the mean edge length);
4. **a random rigid motion** (uniform rotation, translation of ``translate`` times the source's
   sqrt(area)) and an optional rescale (log-uniform in ``scale``).

Ground truth, exact by construction: ``gt_full`` is the set of source vertices of the kept faces;
``corr`` sends each partial vertex to the source vertex of largest barycentric weight at its
closest point on the kept piece *before* noise and motion (its distance is the re-projection
distance, recorded). The pair's full shape may be any mesh with the source's vertex order: the
source itself, or another pose of the same subject (TOSCA), which makes a scan in one pose against
a template in another.

Everything is deterministic for a seed (``numpy.random.default_rng(seed)``).
"""
from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass

import numpy as np

from ..graph import components, face_adjacency
from ..mesh import Mesh, face_areas
from ..operators import face_edge_lengths, lumped_mass, vertex_normals
from . import Sample

log = logging.getLogger(__name__)

KINDS = ("cut", "holes", "scan", "mixed")


class PartialityError(ValueError):
    """Settings or a source mesh from which the engine cannot make a partial shape."""


def _range(name, value, lo=0.0, hi=None, integer=False):
    if len(value) != 2 or value[0] > value[1]:
        raise PartialityError(f"{name} must be a (low, high) pair with low <= high, got {value!r}")
    for v in value:
        if v < lo or (hi is not None and v > hi) or (integer and int(v) != v):
            raise PartialityError(f"{name}: {v!r} is not {'an integer ' if integer else ''}in [{lo}, {hi}]")
    return tuple(int(v) if integer else float(v) for v in value)


@dataclass(frozen=True)
class PartialitySettings:
    """How partial shapes are drawn (all areas are fractions of the source's area).

    Attributes:
        n_vertices: (low, high) vertex count of the re-meshed partial.
        cut_keep: (low, high) area kept by a cut (1 or 2 planes, drawn from ``n_planes``).
        n_planes: (low, high) number of cutting planes.
        hole_area: (low, high) area of the removed geodesic disks, in all (kind ``holes``).
        n_holes: (low, high) number of disks.
        mixed_hole_area: (low, high) area removed by holes after the cut or scan of kind ``mixed``,
            as a fraction of what the cut or scan kept.
        scan_distance: camera distance from the centroid, in bounding radii.
        scan_grazing: smallest ``|cos|`` between a visible face's normal and its viewing ray.
        min_keep, max_keep: accepted area of the largest kept piece.
        noise: normal displacement (std) in mean edge lengths of the partial (0: none).
        rotate: apply a uniform random rotation.
        translate: translation std in units of sqrt(source area).
        scale: (low, high) log-uniform rescale of the partial, or None (same units as the source).
        tries: draws before giving up.
    """

    n_vertices: tuple = (500, 3000)
    cut_keep: tuple = (0.3, 0.75)
    n_planes: tuple = (1, 2)
    hole_area: tuple = (0.2, 0.5)
    n_holes: tuple = (2, 5)
    mixed_hole_area: tuple = (0.1, 0.25)
    scan_distance: float = 3.0
    scan_grazing: float = 0.1
    min_keep: float = 0.15
    max_keep: float = 0.95
    noise: float = 0.0
    rotate: bool = True
    translate: float = 1.0
    scale: tuple | None = None
    tries: int = 20

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        set_("n_vertices", _range("n_vertices", self.n_vertices, 20, integer=True))
        set_("cut_keep", _range("cut_keep", self.cut_keep, 0.01, 1.0))
        set_("n_planes", _range("n_planes", self.n_planes, 1, 3, integer=True))
        set_("hole_area", _range("hole_area", self.hole_area, 0.0, 0.9))
        set_("n_holes", _range("n_holes", self.n_holes, 1, 50, integer=True))
        set_("mixed_hole_area", _range("mixed_hole_area", self.mixed_hole_area, 0.0, 0.9))
        if self.scale is not None:
            set_("scale", _range("scale", self.scale, 1e-9))
        if not 0 < self.min_keep < self.max_keep <= 1:
            raise PartialityError(f"need 0 < min_keep < max_keep <= 1, got {self.min_keep}, {self.max_keep}")
        if self.scan_distance <= 1 or not 0 <= self.scan_grazing < 1:
            raise PartialityError("scan_distance must be > 1 (outside the shape) and scan_grazing in [0, 1)")
        if self.noise < 0 or self.translate < 0 or self.tries < 1:
            raise PartialityError("noise and translate must be >= 0 and tries >= 1")

    @classmethod
    def from_dict(cls, d: dict | None) -> "PartialitySettings":
        """Settings from a mapping; unknown keys are refused with the known list."""
        d = dict(d or {})
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise PartialityError(f"unknown partiality settings {unknown}; known: {sorted(known)}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


# ----------------------------------------------------------------------------- face selection

def largest_piece(F: np.ndarray, keep: np.ndarray, areas: np.ndarray) -> np.ndarray:
    """(m,) bool: the edge-connected component of the kept faces with the largest area."""
    idx = np.flatnonzero(keep)
    if idx.size == 0:
        return keep.copy()
    lab = components(face_adjacency(F[idx]))
    best = np.argmax(np.bincount(lab, weights=areas[idx]))
    out = np.zeros_like(keep)
    out[idx[lab == best]] = True
    return out


def _weighted_quantile(x, w, q):
    order = np.argsort(x)
    cum = np.cumsum(w[order]) / w.sum()
    return float(x[order[min(np.searchsorted(cum, q), x.size - 1)]])


def _unit(rng, n=None):
    x = rng.normal(size=(3,) if n is None else (n, 3))
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def cut_faces(V, F, rng, settings: PartialitySettings, areas) -> np.ndarray:
    """Faces on the kept side of 1-2 random planes (kept area about ``cut_keep``)."""
    C = V[F].mean(axis=1)
    n_planes = int(rng.integers(settings.n_planes[0], settings.n_planes[1] + 1))
    per_plane = rng.uniform(*settings.cut_keep) ** (1.0 / n_planes)
    keep = np.ones(F.shape[0], bool)
    for _ in range(n_planes):
        s = C @ _unit(rng)
        keep &= s >= _weighted_quantile(s, areas, 1.0 - per_plane)
    return keep


def geodesic_distance_solver(V, F):
    """potpourri3d's heat-method distance solver on (V, F) (callable: source vertex -> (n,) distances)."""
    import potpourri3d as pp3d

    return pp3d.MeshHeatMethodDistanceSolver(np.ascontiguousarray(V, float), np.ascontiguousarray(F, np.int64))


def hole_faces(V, F, rng, area_fraction, n_holes, areas, within=None, solver=None) -> np.ndarray:
    """Faces outside ``n_holes`` geodesic disks that hold ``area_fraction`` of the (``within``) area.

    Centres are random vertices of the ``within`` faces (all faces by default); each disk's radius is
    the area quantile of the geodesic distance that gives it its random share.
    """
    within = np.ones(F.shape[0], bool) if within is None else within
    solver = geodesic_distance_solver(V, F) if solver is None else solver
    total = areas[within].sum()
    candidates = np.unique(F[within])
    shares = rng.dirichlet(np.ones(n_holes)) * area_fraction
    keep = within.copy()
    for share in shares:
        centre = int(rng.choice(candidates))
        d = np.asarray(solver.compute_distance(centre))[F].mean(axis=1)
        d_in = np.where(within, d, np.inf)
        order = np.argsort(d_in)
        cum = np.cumsum(areas[order]) / total
        keep[order[: int(np.searchsorted(cum, share)) + 1]] = False
    return keep


# barycentric sample points per face for the depth buffer: centroid, near each corner, near each edge
_SCAN_BARY = np.array([[1, 1, 1], [4, 1, 1], [1, 4, 1], [1, 1, 4], [1, 2, 2], [2, 1, 2], [2, 2, 1]], float)
_SCAN_BARY /= _SCAN_BARY.sum(axis=1, keepdims=True)


class DepthBuffer:
    """The engine's depth buffer for one mesh, its per-mesh quantities computed once: a pinhole camera
    looking at the centroid from a direction sees the faces of :meth:`visible`.

    7 points per face are projected (perspective) onto pixels of 0.7 mean edge lengths at the shape's
    distance; a face is visible when it faces the camera with ``|cos| >= scan_grazing`` and at least 4
    of its points are within a tolerance (half an edge, plus the pixel's depth slope) of the nearest
    depth in their pixel. ``V`` (n, 3), ``F`` (m, 3), ``areas`` (m,) face areas.
    """

    def __init__(self, V, F, settings: PartialitySettings, areas):
        self.settings = settings
        self.centroid = (V[F].mean(axis=1) * areas[:, None]).sum(0) / areas.sum()
        self.radius = np.linalg.norm(V - self.centroid, axis=1).max()
        self.edge = float(face_edge_lengths(V, F).mean())
        self.points = _SCAN_BARY @ V[F]                                   # (m, 7, 3)
        N = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
        self.normals = N / np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)

    def visible(self, direction) -> np.ndarray:
        """(m,) bool: the faces seen by the camera looking along ``direction`` (3,)."""
        settings, edge = self.settings, self.edge
        z = np.asarray(direction, float) / np.linalg.norm(direction)
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        distance = settings.scan_distance * self.radius
        P = self.points - (self.centroid - distance * z)                  # (m, 7, 3) from the eye
        depth = P @ z
        pix = 0.7 * edge / distance                                      # pixel size in image units
        iu = np.floor((P @ x) / depth / pix).astype(np.int64)
        iv = np.floor((P @ y) / depth / pix).astype(np.int64)
        iu, iv = iu.ravel() - iu.min(), iv.ravel() - iv.min()
        pixel = iu * (int(iv.max()) + 1) + iv                             # one integer per pixel
        side = (int(iu.max()) + 1) * (int(iv.max()) + 1)
        inv = pixel if side <= 1 << 24 else np.unique(pixel, return_inverse=True)[1].ravel()
        buf = np.full(int(inv.max()) + 1, np.inf)
        np.minimum.at(buf, inv, depth.ravel())
        ray = P[:, 0] / np.linalg.norm(P[:, 0], axis=1, keepdims=True)
        cos = -np.einsum("ij,ij->i", self.normals, ray)
        tol = 0.5 * edge + 0.7 * edge / np.maximum(cos, settings.scan_grazing)
        seen = (depth.ravel() <= buf[inv] + np.repeat(tol, _SCAN_BARY.shape[0])).reshape(depth.shape)
        return (cos >= settings.scan_grazing) & (seen.sum(axis=1) >= 4)


def scan_faces(V, F, rng, settings: PartialitySettings, areas, direction=None) -> np.ndarray:
    """Faces seen by a pinhole camera looking at the centroid from ``direction`` (random from ``rng`` by
    default): :class:`DepthBuffer` for one view."""
    z = _unit(rng) if direction is None else direction
    return DepthBuffer(V, F, settings, areas).visible(z)


def select_faces(V, F, kind: str, rng, settings: PartialitySettings, areas=None, solver=None) -> np.ndarray:
    """(m,) bool faces kept by one draw of ``kind`` (before the largest piece is taken)."""
    areas = face_areas(V, F) if areas is None else areas
    if kind == "cut":
        return cut_faces(V, F, rng, settings, areas)
    if kind == "holes":
        n = int(rng.integers(settings.n_holes[0], settings.n_holes[1] + 1))
        return hole_faces(V, F, rng, rng.uniform(*settings.hole_area), n, areas, solver=solver)
    if kind == "scan":
        return scan_faces(V, F, rng, settings, areas)
    if kind == "mixed":
        base = cut_faces(V, F, rng, settings, areas) if rng.random() < 0.5 else scan_faces(V, F, rng, settings, areas)
        base = largest_piece(F, base, areas)
        n = int(rng.integers(settings.n_holes[0], settings.n_holes[1] + 1))
        return hole_faces(V, F, rng, rng.uniform(*settings.mixed_hole_area), n, areas, within=base, solver=solver)
    raise PartialityError(f"unknown partiality kind {kind!r}; expected one of {KINDS}")


# ----------------------------------------------------------------------------- partial shapes

def submesh(V, F, keep_faces):
    """(V', F', vid): the kept faces as a mesh of their own; ``vid`` (n',) source vertex ids."""
    Fk = F[keep_faces]
    vid = np.unique(Fk)
    new = -np.ones(V.shape[0], np.int64)
    new[vid] = np.arange(vid.size)
    return V[vid], new[Fk], vid


def random_motion(rng, rotate: bool, translate: float, length: float, scale=None):
    """(R (3, 3), t (3,), s): a uniform random rotation, a Gaussian translation and a log-uniform scale."""
    from scipy.spatial.transform import Rotation

    R = Rotation.random(random_state=rng).as_matrix() if rotate else np.eye(3)
    t = rng.normal(size=3) * translate * length
    s = 1.0 if scale is None else float(np.exp(rng.uniform(np.log(scale[0]), np.log(scale[1]))))
    return R, t, s


def make_partial(source: Mesh, kind: str, seed, settings: PartialitySettings | None = None,
                 full: Mesh | None = None, name: str | None = None, cls: str | None = None) -> Sample:
    """One partial shape of ``source`` as a :class:`~mmpartial.data.Sample` against ``full``.

    Args:
        source: the mesh the partial is cut from (V (n, 3), F).
        kind: one of :data:`KINDS`.
        seed: anything ``numpy.random.default_rng`` takes (e.g. an int or a list of ints).
        full: the pair's full shape (default ``source``); must have the source's vertex count (same
            vertex order, e.g. another pose of the same subject).
        name, cls: the sample's name and class (defaults from the source's name).

    Returns:
        Sample with ``gt_partial`` all True, ``fold`` None and ``meta``: kind, kept area fraction,
        vertex counts, re-projection distance (max and mean, source units), noise, rotation,
        translation, scale, seed.
    """
    settings = settings or PartialitySettings()
    full = source if full is None else full
    if full.n_vertices != source.n_vertices:
        raise PartialityError(f"{full.name}: {full.n_vertices} vertices, the source {source.name} has "
                              f"{source.n_vertices}; a full shape needs the source's vertex order")
    if kind not in KINDS:
        raise PartialityError(f"unknown partiality kind {kind!r}; expected one of {KINDS}")
    rng = np.random.default_rng(seed)
    V, F = source.V, source.F
    areas = face_areas(V, F)
    solver = geodesic_distance_solver(V, F) if kind in ("holes", "mixed") else None
    for attempt in range(settings.tries):
        keep = largest_piece(F, select_faces(V, F, kind, rng, settings, areas, solver), areas)
        frac = float(areas[keep].sum() / areas.sum())
        if settings.min_keep <= frac <= settings.max_keep and keep.sum() >= 8:
            break
        log.debug("%s %s: draw %d kept %.3f of the area, drawn again", source.name, kind, attempt, frac)
    else:
        raise PartialityError(f"{source.name}: no {kind} draw kept between {settings.min_keep} and "
                              f"{settings.max_keep} of the area in {settings.tries} tries")
    Vs, Fs, vid = submesh(V, F, keep)
    Vp, Fp, corr, dist = _remesh_with_map(Vs, Fs, vid, rng, settings.n_vertices)
    length = float(np.sqrt(areas.sum()))
    if settings.noise > 0:
        edge = face_edge_lengths(Vp, Fp).mean()
        Vp = Vp + vertex_normals(Vp, Fp) * rng.normal(size=(Vp.shape[0], 1)) * settings.noise * edge
    R, t, s = random_motion(rng, settings.rotate, settings.translate, length, settings.scale)
    centre = Vp.mean(axis=0)
    Vp = s * ((Vp - centre) @ R.T + centre + t)
    gt_full = np.zeros(full.n_vertices, bool)
    gt_full[vid] = True
    base = source.name
    meta = {"kind": kind, "source": base, "full": full.name, "area_fraction": frac,
            "n_vertices": int(Vp.shape[0]), "n_source_vertices_kept": int(vid.size),
            "reprojection_max": float(dist.max()), "reprojection_mean": float(dist.mean()),
            "noise": settings.noise, "rotation": R.tolist(), "translation": t.tolist(), "scale": s,
            "seed": np.asarray(seed).tolist()}
    name = name or f"{base}_{kind}"
    partial = Mesh.from_arrays(Vp, Fp, name=name, quiet=True)
    return Sample(name=name, cls=cls or base, partial=partial, full=full, gt_full=gt_full,
                  gt_partial=np.ones(partial.n_vertices, bool), corr=corr, meta=meta)


def _remesh_with_map(Vs, Fs, vid, rng, n_range):
    """Re-mesh the kept piece; returns (V, F, corr to source vertices, re-projection distance)."""
    from ..decimate import project
    from .synthetic import _remesh

    target = int(rng.integers(n_range[0], n_range[1] + 1))
    fraction = min(0.95, target / Vs.shape[0])
    Vp, Fp = _remesh(Vs, Fs, fraction, rng)
    m = project(Vp, Vs, Fs)
    return Vp, Fp, vid[m.nearest_vertex], m.distance


def area_fraction(sample: Sample) -> float:
    """Ground-truth area over the full shape's area (lumped mass)."""
    mass = lumped_mass(sample.full.V, sample.full.F)
    return float(mass[sample.gt_full].sum() / mass.sum())
