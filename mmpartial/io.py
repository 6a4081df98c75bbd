"""Reading and writing meshes with vertex order kept exactly.

OFF, PLY and OBJ are parsed by potpourri3d's ``read_polygon_mesh``, which returns the file's
vertices in file order and its raw polygons (trimesh's default processing merges and reorders
vertices, which would break ground truth that refers to vertex indices). STL stores every triangle
with its own three corners, so it has no vertex indexing to keep: it is read by trimesh, which welds
coincident corners (documented repair).

Writers: OFF (lossless, ``%.17g``) and PLY through trimesh (float32 coordinates, per-vertex RGBA
colour and an optional scalar ``quality`` property, which MeshLab shows as vertex quality).
"""
from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np

from .mesh import Mesh, MeshError, MeshWarning, validate_mesh

READ_FORMATS = (".off", ".ply", ".obj", ".stl")


class MeshReadError(MeshError):
    """A mesh file that is missing, unreadable or corrupt."""


def _triangulate(polygons, path) -> tuple[np.ndarray, int]:
    """Fan-triangulate polygons; returns (m, 3) int64 faces and how many polygons had > 3 corners."""
    tris, n_poly = [], 0
    for j, poly in enumerate(polygons):
        if len(poly) < 3:
            raise MeshReadError(f"{path}: face {j} has {len(poly)} vertices (need at least 3)")
        if len(poly) > 3:
            n_poly += 1
        for a in range(1, len(poly) - 1):
            tris.append((poly[0], poly[a], poly[a + 1]))
    return np.asarray(tris, dtype=np.int64).reshape(-1, 3), n_poly


def _read_raw(path: Path):
    suffix = path.suffix.lower()
    if suffix == ".stl":
        import trimesh

        try:
            tm = trimesh.load_mesh(str(path), file_type="stl", process=False)
        except Exception as exc:  # trimesh raises many types on corrupt input
            raise MeshReadError(f"{path}: cannot parse STL ({exc})") from exc
        tm.merge_vertices(digits_vertex=12)
        return np.asarray(tm.vertices), np.asarray(tm.faces).tolist(), "welded STL corners"
    import potpourri3d as pp3d

    try:
        V, polygons = pp3d.read_polygon_mesh(str(path))
    except Exception as exc:
        raise MeshReadError(f"{path}: cannot parse {suffix[1:].upper()} file ({exc})") from exc
    return np.asarray(V), polygons, None


def read_mesh(path, validate: bool = True, quiet: bool = False) -> Mesh:
    """Read a mesh file into a validated :class:`~mmpartial.mesh.Mesh`.

    Args:
        path: an ``.off``, ``.ply``, ``.obj`` or ``.stl`` file.
        validate: run :func:`~mmpartial.mesh.validate_mesh` (errors on unusable input).
        quiet: keep validation warnings in ``mesh.report`` instead of emitting them.

    Raises:
        MeshReadError: missing file, unknown format, unparsable content.
        MeshError: content that fails validation (NaN coordinates, bad indices, ...).
    """
    path = Path(path)
    if not path.is_file():
        raise MeshReadError(f"{path}: no such file")
    if path.suffix.lower() not in READ_FORMATS:
        raise MeshReadError(f"{path}: unknown mesh format {path.suffix!r} (expected one of {READ_FORMATS})")
    if os.path.getsize(path) == 0:
        raise MeshReadError(f"{path}: empty file")
    V, polygons, note = _read_raw(path)
    if V.ndim != 2 or V.shape[0] == 0:
        raise MeshReadError(f"{path}: no vertices could be read")
    F, n_poly = _triangulate(polygons, path)
    if n_poly and not quiet:
        warnings.warn(f"{path}: {n_poly} non-triangle faces fan-triangulated", MeshWarning, stacklevel=2)
    if note and not quiet:
        warnings.warn(f"{path}: {note}", MeshWarning, stacklevel=2)
    if not validate:
        return Mesh(V=V.astype(np.float64), F=F, name=path.stem, path=str(path))
    V, F, report = validate_mesh(V, F, source=str(path), quiet=quiet)
    report.triangulated_polygons = n_poly
    if n_poly:
        report.warnings.insert(0, f"{n_poly} non-triangle faces fan-triangulated")
    return Mesh(V=V, F=F, name=path.stem, path=str(path), report=report)


def write_off(path, V, F) -> None:
    """Write an OFF file with full float64 precision (atomic: written to a temporary file first)."""
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    with open(tmp, "w") as fh:
        fh.write(f"OFF\n{V.shape[0]} {F.shape[0]} 0\n")
        np.savetxt(fh, V, fmt="%.17g")
        np.savetxt(fh, np.hstack([np.full((F.shape[0], 1), 3), F]), fmt="%d")
    os.replace(tmp, path)


def write_ply(path, V, F, colors=None, quality=None) -> None:
    """Write a PLY file (ASCII) for viewers.

    Args:
        colors: optional (n, 3) or (n, 4) uint8 (or float in [0, 1]) per-vertex colours.
        quality: optional (n,) float per-vertex scalar, written as the ``quality`` property.
    """
    import trimesh

    V = np.asarray(V, dtype=np.float64)
    n = V.shape[0]
    tm = trimesh.Trimesh(V, np.asarray(F, dtype=np.int64), process=False)
    if colors is not None:
        colors = np.asarray(colors)
        if colors.shape[0] != n:
            raise ValueError(f"colors has {colors.shape[0]} rows, mesh has {n} vertices")
        if colors.dtype.kind == "f":
            colors = np.clip(np.round(colors * 255), 0, 255).astype(np.uint8)
        tm.visual.vertex_colors = colors
    if quality is not None:
        quality = np.asarray(quality, dtype=np.float32).reshape(-1)
        if quality.shape[0] != n:
            raise ValueError(f"quality has {quality.shape[0]} values, mesh has {n} vertices")
        tm.vertex_attributes["quality"] = quality
    data = trimesh.exchange.ply.export_ply(tm, encoding="ascii", include_attributes=True)
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def write_mesh(path, V, F, **kwargs) -> None:
    """Write by suffix: ``.off`` or ``.ply`` (keyword arguments go to :func:`write_ply`)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".off":
        write_off(path, V, F)
    elif suffix == ".ply":
        write_ply(path, V, F, **kwargs)
    else:
        raise ValueError(f"{path}: can write .off or .ply, not {suffix!r}")
