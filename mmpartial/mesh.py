"""Triangle meshes and their validation.

A mesh is a pair of arrays: ``V`` (n, 3) float64 vertex positions and ``F`` (m, 3) int64 faces
(0-based vertex indices). Validation never re-indexes vertices: ground truth refers to vertex and
face indices, so every repair keeps vertex ``i`` as vertex ``i``.

What validation does with each problem (see README, "Mesh validation"):

============================  =========  ==============================================================
problem                       action     repair / note
============================  =========  ==============================================================
NaN / inf coordinates         error      nothing sensible can be repaired
face index out of range       error      ``F`` refers to vertices that do not exist
non-triangle faces            warning    polygons are fan-triangulated (files: :mod:`mmpartial.io`;
                                         arrays: (m, 4) quads split along their 0-2 diagonal)
face with a repeated vertex   warning    face removed (it has no area); vertices untouched
duplicated face               warning    kept (face indices stay those of the file); counts twice
zero-area face (collinear)    warning    kept; its cotangent weights are zeroed by the operators
zero total area               error      every face is degenerate (no surface); also face areas that
                                         overflow float64 (coordinates too large)
unreferenced vertices         warning    kept (indices preserved); excluded from spectra (pinned)
non-manifold edges            warning    kept; an edge with one face is boundary, >2 faces is not
several connected components  warning    kept; Neumann spectra then have several zero eigenvalues
empty mesh                    error      no vertices or no faces
============================  =========  ==============================================================
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from .graph import adjacency, components


ZERO_AREA_RTOL = 1e-12  # a face is "zero-area" below this fraction of the mean face area


class MeshError(ValueError):
    """A mesh that cannot be used; the message says which file, what is wrong and where."""


class MeshWarning(UserWarning):
    """A mesh problem that was repaired or tolerated, as documented in :mod:`mmpartial.mesh`."""


@dataclass
class ValidationReport:
    """What validation found. Index arrays are 0-based into the *original* ``V`` / ``F``."""

    n_vertices: int = 0
    n_faces: int = 0
    removed_faces: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    zero_area_faces: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    duplicate_faces: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    unreferenced_vertices: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    nonmanifold_edges: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    n_components: int = 1
    triangulated_polygons: int = 0
    warnings: list = field(default_factory=list)
    kept_faces: np.ndarray | None = None  # (m',) original index of each face of the validated F

    def original_face(self, f):
        """Index in the original (triangulated) face list of face ``f`` of the validated ``F``."""
        return f if self.kept_faces is None else self.kept_faces[f]

    @property
    def clean(self) -> bool:
        return not self.warnings


@dataclass
class Mesh:
    """A validated triangle mesh.

    Attributes:
        V: (n, 3) float64 vertex positions.
        F: (m, 3) int64 faces, 0-based.
        name: a label (file stem by default).
        path: the file it came from, if any.
        report: the :class:`ValidationReport`.
    """

    V: np.ndarray
    F: np.ndarray
    name: str = "mesh"
    path: str | None = None
    report: ValidationReport | None = None

    @property
    def n_vertices(self) -> int:
        return int(self.V.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.F.shape[0])

    @classmethod
    def from_arrays(cls, V, F, name="mesh", path=None, quiet=False) -> "Mesh":
        """Validate ``V``, ``F`` and wrap them; see :func:`validate_mesh`."""
        V, F, report = validate_mesh(V, F, source=path or name, quiet=quiet)
        return cls(V=V, F=F, name=name, path=path, report=report)


def _where(source) -> str:
    return f"{source}: " if source else ""


def _first(idx, n=5) -> str:
    idx = np.asarray(idx)
    head = ", ".join(str(x) for x in idx[:n].tolist())
    return head + (", ..." if idx.size > n else "")


def edge_face_counts(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique undirected edges (e, 2) with ``e[:,0] < e[:,1]``, sorted, and how many faces use each."""
    F = np.asarray(F, dtype=np.int64)
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    a, b = np.minimum(E[:, 0], E[:, 1]), np.maximum(E[:, 0], E[:, 1])
    n = int(F.max()) + 1 if F.size else 1
    keys, counts = np.unique(a * n + b, return_counts=True)  # 1-D keys: several times faster than axis=0
    return np.stack([keys // n, keys % n], axis=1), counts


def face_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m,) triangle areas."""
    return 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)


def duplicate_faces(F: np.ndarray, exclude=None) -> np.ndarray:
    """Indices of faces whose vertex set equals that of an earlier face (``exclude``: ignore these)."""
    keep = np.ones(F.shape[0], bool)
    if exclude is not None:
        keep[np.asarray(exclude, dtype=np.int64)] = False
    idx = np.flatnonzero(keep)
    _, first = np.unique(np.sort(F[idx], axis=1), axis=0, return_index=True)
    dup = np.ones(idx.size, bool)
    dup[first] = False
    return idx[dup]


def component_labels(n: int, F: np.ndarray) -> np.ndarray:
    """(n,) int connected-component label of each vertex in the edge graph of ``F``."""
    return components(adjacency(F, n))


def n_components(n: int, F: np.ndarray, referenced: np.ndarray | None = None) -> int:
    """Connected components among referenced vertices (unreferenced ones are not counted)."""
    if F.size == 0:
        return 0
    labels = component_labels(n, F)
    if referenced is None:
        referenced = np.zeros(n, bool)
        referenced[F.ravel()] = True
    return int(np.unique(labels[referenced]).size)


def validate_mesh(V, F, source: str | None = None, quiet: bool = False):
    """Check a triangle mesh and apply the documented repairs.

    Args:
        V: (n, 3) array-like of vertex positions.
        F: (m, 3) array-like of 0-based triangle indices.
        source: file name or label used in messages.
        quiet: collect warnings in the report without emitting them.

    Returns:
        ``(V, F, report)``: V as (n, 3) float64 (unchanged), F as (m', 3) int64 with faces that have
        a repeated vertex removed (``report.kept_faces`` maps the new face indices to the original
        ones; None when nothing was removed), and a :class:`ValidationReport`.

    Raises:
        MeshError: on NaN/inf coordinates, out-of-range or negative indices, wrong shapes, empty mesh,
            zero total area (no non-degenerate face) or face areas that overflow float64.
    """
    where = _where(source)
    V = np.asarray(V)
    F = np.asarray(F)
    if V.ndim != 2 or V.shape[1] != 3:
        raise MeshError(f"{where}vertices must have shape (n, 3), got {V.shape}")
    n_quads = 0
    if F.ndim == 2 and F.shape[1] == 4 and F.shape[0] > 0:
        n_quads = F.shape[0]
        F = np.stack([F[:, [0, 1, 2]], F[:, [0, 2, 3]]], axis=1).reshape(-1, 3)
    if F.ndim != 2 or F.shape[1] != 3:
        raise MeshError(f"{where}faces must have shape (m, 3) (triangles) or (m, 4) (quads), got {F.shape}")
    if V.shape[0] == 0 or F.shape[0] == 0:
        raise MeshError(f"{where}empty mesh ({V.shape[0]} vertices, {F.shape[0]} faces)")
    if not np.issubdtype(F.dtype, np.integer):
        if not np.all(np.mod(F, 1) == 0):
            raise MeshError(f"{where}face indices must be integers")
    V = V.astype(np.float64, copy=False)
    F = F.astype(np.int64, copy=False)
    bad_v = np.flatnonzero(~np.isfinite(V).all(axis=1))
    if bad_v.size:
        raise MeshError(f"{where}{bad_v.size} vertices have NaN/inf coordinates (vertex {_first(bad_v)})")
    n = V.shape[0]
    bad_f = np.flatnonzero(((F < 0) | (F >= n)).any(axis=1))
    if bad_f.size:
        raise MeshError(
            f"{where}{bad_f.size} faces index vertices outside [0, {n - 1}] "
            f"(face {_first(bad_f)}: {F[bad_f[0]].tolist()})"
        )

    report = ValidationReport(n_vertices=n, n_faces=F.shape[0], triangulated_polygons=n_quads)

    def warn(msg):
        report.warnings.append(msg)
        if not quiet:
            warnings.warn(where + msg, MeshWarning, stacklevel=3)

    if n_quads:
        warn(f"{n_quads} quads split into two triangles each (quad q -> faces 2q, 2q+1)")

    repeated = np.flatnonzero((F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0]))
    if repeated.size:
        warn(f"removed {repeated.size} faces with a repeated vertex (face {_first(repeated)})")
    duplicate = duplicate_faces(F, exclude=repeated)
    if duplicate.size:
        # kept, so that face indices (which ground truth may use) stay those of the file
        report.duplicate_faces = duplicate
        warn(
            f"{duplicate.size} duplicated faces kept (same three vertices as an earlier face; face "
            f"{_first(duplicate)}); they count twice in stiffness and mass"
        )
    if repeated.size:
        report.removed_faces = repeated
        if repeated.size == F.shape[0]:
            raise MeshError(f"{where}no valid faces left (every face has a repeated vertex)")
        report.kept_faces = np.delete(np.arange(F.shape[0]), repeated)
        F = F[report.kept_faces]

    with np.errstate(over="ignore", invalid="ignore"):
        areas = face_areas(V, F)
        total = float(areas.sum())
    if not np.isfinite(total):
        raise MeshError(f"{where}face areas overflow float64 (coordinates up to {np.abs(V).max():.3g}); "
                        "rescale the mesh")
    if not total > 0:
        which = "the only face is" if F.shape[0] == 1 else f"all {F.shape[0]} faces are"
        raise MeshError(f"{where}zero total area: {which} degenerate (collinear or coincident corners), "
                        "there is no surface to compute on")
    tiny = np.flatnonzero(areas <= ZERO_AREA_RTOL * max(areas.mean(), np.finfo(float).tiny))
    if tiny.size:
        report.zero_area_faces = report.original_face(tiny)
        warn(
            f"{tiny.size} zero-area faces kept, their cotangent weights and mass are zero "
            f"(face {_first(report.zero_area_faces)})"
        )

    referenced = np.zeros(n, bool)
    referenced[F.ravel()] = True
    unref = np.flatnonzero(~referenced)
    if unref.size:
        report.unreferenced_vertices = unref
        warn(f"{unref.size} unreferenced vertices kept and pinned to zero in spectra (vertex {_first(unref)})")

    edges, counts = edge_face_counts(F)
    nm = edges[counts > 2]
    if nm.shape[0]:
        report.nonmanifold_edges = nm
        warn(f"{nm.shape[0]} non-manifold edges (more than two faces), e.g. {nm[0].tolist()}")

    labels = component_labels(n, F)
    sizes = np.sort(np.bincount(labels[referenced]))[::-1]
    sizes = sizes[sizes > 0]
    report.n_components = int(sizes.size)
    if report.n_components > 1:
        warn(f"{report.n_components} connected components kept (vertex counts {_first(sizes)})")
    return V, F, report
