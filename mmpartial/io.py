"""Reading and writing meshes with vertex order kept exactly.

Readers keep the file's vertices in file order and its faces in file order (ground truth refers to
vertex and face indices). Which parser reads what, and why:

* OFF and OBJ: the strict parsers here. potpourri3d's ``read_polygon_mesh`` turns ``nan``, ``inf``
  and non-numeric tokens silently into 0 (so corrupt files would load as valid meshes and NaN/inf
  could not be reported), and it crashes on OBJ's negative (relative) indices; trimesh's default
  processing merges and reorders vertices.
* PLY: plyfile. potpourri3d's PLY reader crashed the interpreter (segmentation fault) or hung on
  truncated PLY files, and trimesh's PLY loader reorders faces of mixed polygon sizes and silently
  drops a truncated face list.
* STL: trimesh (``process=False``, ASCII and binary). STL stores every triangle with its own three
  corners, so it has no vertex indexing to keep; corners with bit-identical coordinates are welded
  here, numbered in order of first appearance (documented repair, with a warning).

Polygons with more than three corners are fan-triangulated (warning): polygon ``[a, b, c, d]``
becomes ``[a, b, c]``, ``[a, c, d]``.

Writers (all atomic: a temporary file, then a rename):

* OFF and OBJ: ASCII, coordinates printed with ``%.17g`` (a lossless float64 round trip);
* PLY: ASCII with ``double`` coordinates (lossless), optional per-vertex ``red green blue alpha``
  (uchar) and a scalar ``quality`` (float) property, which MeshLab shows as vertex quality and
  Polyscope as a scalar;
* STL: binary, through trimesh (float32 corners; STL cannot store vertex indices).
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
    try:
        F = np.asarray(polygons, dtype=np.int64)
    except OverflowError:
        raise MeshReadError(f"{path}: a face index does not fit in 64 bits") from None
    except (ValueError, TypeError):  # ragged: mixed polygon sizes
        F = None
    if F is not None and F.ndim == 2 and F.shape[1] == 3:
        return F, 0
    if F is not None and F.size == 0:
        return np.zeros((0, 3), np.int64), 0
    tris, n_poly = [], 0
    for j, poly in enumerate(polygons):
        if len(poly) < 3:
            raise MeshReadError(f"{path}: face {j} has {len(poly)} vertices (need at least 3)")
        if len(poly) > 3:
            n_poly += 1
        for a in range(1, len(poly) - 1):
            tris.append((poly[0], poly[a], poly[a + 1]))
    try:
        return np.asarray(tris, dtype=np.int64).reshape(-1, 3), n_poly
    except OverflowError:
        raise MeshReadError(f"{path}: a face index does not fit in 64 bits") from None


def weld_corners(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weld bit-identical triangle corners.

    Args:
        corners: (m, 3, 3) float corner positions (an STL file's content).

    Returns:
        V (n, 3) float64 unique corners in order of first appearance, F (m, 3) int64.
    """
    C = np.ascontiguousarray(np.asarray(corners, dtype=np.float64).reshape(-1, 3))
    _, first, inverse = np.unique(C, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)  # unique rows sorted by first appearance
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    V = C[first[order]]
    F = rank[inverse.reshape(-1)].reshape(-1, 3).astype(np.int64)
    return V, F


def _floats(tokens, path, lineno, what):
    try:
        return [float(t) for t in tokens]
    except ValueError:
        raise MeshReadError(f"{path}: line {lineno}: cannot parse {what} {' '.join(tokens)!r}") from None


def _ints(tokens, path, lineno, what):
    try:
        return [int(t) for t in tokens]
    except ValueError:
        raise MeshReadError(f"{path}: line {lineno}: cannot parse {what} {' '.join(tokens)!r}") from None


def _parse_off_fast(body, nv, nf):
    """Vectorised path for the common case (3 coordinates per vertex line, triangles only).

    Returns None whenever anything is unusual, so that the strict loop below parses the file and
    reports the exact line; ``nan``/``inf`` parse here as numbers and are rejected by validation.
    """
    vlines = [t for _, t in body[:nv]]
    flines = [t for _, t in body[nv:nv + nf]]
    if any(len(t) != 3 for t in vlines) or any(len(t) != 4 or t[0] != "3" for t in flines):
        return None
    try:
        V = np.array(vlines, dtype=np.float64).reshape(nv, 3)
        F = np.array([t[1:] for t in flines], dtype=np.int64).reshape(nf, 3)
    except (ValueError, OverflowError):
        return None
    return V, F


def _parse_off(text: str, path) -> tuple[np.ndarray, list]:
    """Strict OFF (also COFF/NOFF/CNOFF: extra per-vertex columns ignored; per-face colours ignored)."""
    lines = [(i + 1, ln.split("#", 1)[0].split()) for i, ln in enumerate(text.splitlines())]
    lines = [(i, t) for i, t in lines if t]
    if not lines or not lines[0][1][0].upper().endswith("OFF") or len(lines[0][1][0]) > 6:
        raise MeshReadError(f"{path}: cannot parse OFF file (first word is not OFF)")
    head = lines[0][1][1:]
    body = lines[1:]
    if not head:
        if not body:
            raise MeshReadError(f"{path}: cannot parse OFF file (no vertex/face counts)")
        (lineno, head), body = body[0], body[1:]
    else:
        lineno = lines[0][0]
    counts = _ints(head[:3], path, lineno, "counts")
    if len(counts) < 2 or min(counts[:2]) < 0:
        raise MeshReadError(f"{path}: line {lineno}: bad OFF counts {' '.join(head)!r}")
    nv, nf = counts[0], counts[1]
    if len(body) < nv + nf:
        raise MeshReadError(
            f"{path}: cannot parse OFF file (truncated: header promises {nv} vertices and {nf} faces, "
            f"the file has {len(body)} data lines)"
        )
    fast = _parse_off_fast(body, nv, nf)
    if fast is not None:
        return fast
    V = np.empty((nv, 3))
    for r, (ln, tok) in enumerate(body[:nv]):
        if len(tok) < 3:
            raise MeshReadError(f"{path}: line {ln}: vertex {r} has {len(tok)} coordinates (need 3)")
        V[r] = _floats(tok[:3], path, ln, f"vertex {r}")
    polygons = []
    for r, (ln, tok) in enumerate(body[nv:nv + nf]):
        vals = _ints(tok, path, ln, f"face {r}") if all(t.lstrip("-").isdigit() for t in tok) else None
        if vals is None:  # per-face colours may be floats: parse the polygon part only
            k = _ints(tok[:1], path, ln, f"face {r}")[0]
            vals = [k] + _ints(tok[1:1 + k], path, ln, f"face {r}")
        k = vals[0]
        if k < 0 or len(vals) < k + 1:
            raise MeshReadError(f"{path}: line {ln}: face {r} announces {k} vertices but lists {len(vals) - 1}")
        polygons.append(vals[1:k + 1])
    return V, polygons


def _parse_obj(text: str, path) -> tuple[np.ndarray, list]:
    """Strict OBJ: ``v`` and ``f`` records (``f a/b/c ...``; negative indices are relative);
    other records (vt, vn, g, o, s, usemtl, l, ...) are ignored."""
    V, polygons = [], []
    for i, line in enumerate(text.splitlines()):
        tok = line.split("#", 1)[0].split()
        if not tok:
            continue
        if tok[0] == "v":
            if len(tok) < 4:
                raise MeshReadError(f"{path}: line {i + 1}: vertex has {len(tok) - 1} coordinates (need 3)")
            V.append(_floats(tok[1:4], path, i + 1, "vertex"))
        elif tok[0] == "f":
            idx = _ints([t.split("/", 1)[0] for t in tok[1:]], path, i + 1, "face")
            if any(j == 0 for j in idx):
                raise MeshReadError(f"{path}: line {i + 1}: OBJ indices are 1-based, found 0")
            polygons.append([j - 1 if j > 0 else len(V) + j for j in idx])
    return np.asarray(V, dtype=np.float64).reshape(-1, 3), polygons


PLY_SIZES = {"char": 1, "int8": 1, "uchar": 1, "uint8": 1, "short": 2, "int16": 2, "ushort": 2, "uint16": 2,
             "int": 4, "int32": 4, "uint": 4, "uint32": 4, "float": 4, "float32": 4, "double": 8, "float64": 8}
MAX_HEADER_BYTES = 1 << 16


def _check_ply_counts(path: Path) -> None:
    """Refuse a PLY whose header promises more rows than the file can hold, before plyfile allocates
    them (a header ``element face 999999999`` over a few bytes made plyfile run for a minute).

    Lower bounds: ASCII, one line per row; binary, the fixed-size properties plus each list's count
    per row. Headers this check cannot follow are left to plyfile, which reports them.
    """
    size = os.path.getsize(path)
    with open(path, "rb") as fh:
        head = fh.read(MAX_HEADER_BYTES)
    end = head.find(b"end_header")
    if end < 0:
        return
    nl = head.find(b"\n", end)
    body_start = nl + 1 if nl >= 0 else len(head)
    fmt, elements = None, []  # [name, count, min bytes per row]
    for line in head[:end].decode("ascii", errors="replace").splitlines():
        tok = line.split()
        if not tok:
            continue
        if tok[0] == "format" and len(tok) > 1:
            fmt = tok[1]
        elif tok[0] == "element" and len(tok) >= 3:
            try:
                elements.append([tok[1], int(tok[2]), 0])
            except ValueError:
                return
        elif tok[0] == "property" and elements and len(tok) >= 3:
            kind = tok[2] if tok[1] == "list" else tok[1]
            if kind not in PLY_SIZES:
                return
            elements[-1][2] += PLY_SIZES[kind]
    if fmt is None or not elements:
        return
    if any(count < 0 for _, count, _ in elements):
        bad = next(e for e in elements if e[1] < 0)
        raise MeshReadError(f"{path}: cannot parse PLY file (element {bad[0]!r} has a negative count {bad[1]})")
    body = size - body_start
    if fmt == "ascii":
        with open(path, "rb") as fh:
            fh.seek(body_start)
            lines = sum(chunk.count(b"\n") for chunk in iter(lambda: fh.read(1 << 20), b"")) + 1
        need, unit = sum(count for _, count, _ in elements), "lines"
        have = lines
    else:
        need, unit = sum(count * row for _, count, row in elements), "bytes"
        have = body
    if need > have:
        promised = ", ".join(f"{count} {name}" for name, count, _ in elements)
        raise MeshReadError(f"{path}: cannot parse PLY file (truncated or corrupt header: it promises {promised}, "
                            f"which need at least {need} {unit} of data; the file has {have})")


def _check_stl(path: Path) -> None:
    """Binary STL: 80-byte header, uint32 triangle count, 50 bytes per triangle; anything else must be
    ASCII (starting with ``solid``). Refuses before trimesh allocates from a corrupt count."""
    size = os.path.getsize(path)
    with open(path, "rb") as fh:
        head = fh.read(84)
    ascii_like = head.lstrip()[:5].lower() == b"solid"
    if size >= 84:
        count = int.from_bytes(head[80:84], "little")
        if 84 + 50 * count == size:
            return
        if not ascii_like:
            raise MeshReadError(
                f"{path}: cannot parse STL (not ASCII, which starts with 'solid', and not binary: its header "
                f"promises {count} triangles, {84 + 50 * count} bytes, the file has {size} bytes)")
    elif not ascii_like:
        raise MeshReadError(f"{path}: cannot parse STL ({size} bytes: too short for a binary STL, "
                            "and not ASCII, which starts with 'solid')")


def _read_ply(path: Path):
    """PLY (ASCII or binary) through plyfile: vertices in file order, polygons as stored."""
    import plyfile

    _check_ply_counts(path)
    try:
        ply = plyfile.PlyData.read(str(path))
        vert = ply["vertex"]
        V = np.column_stack([vert["x"], vert["y"], vert["z"]]).astype(np.float64)
        faces = ply["face"] if "face" in ply else None
        if faces is None:
            raise MeshReadError(f"{path}: PLY file has no 'face' element")
        names = faces.data.dtype.names
        prop = "vertex_indices" if "vertex_indices" in names else "vertex_index"
        polygons = [np.asarray(p, dtype=np.int64).tolist() for p in faces[prop]]
    except MeshReadError:
        raise
    except Exception as exc:  # plyfile raises header/element parse errors, KeyError, ValueError
        raise MeshReadError(f"{path}: cannot parse PLY file ({exc})") from exc
    return V, polygons


def _read_raw(path: Path):
    suffix = path.suffix.lower()
    if suffix == ".stl":
        import trimesh

        _check_stl(path)
        try:
            tm = trimesh.load_mesh(str(path), file_type="stl", process=False)
            corners = np.asarray(tm.vertices)[np.asarray(tm.faces)]
        except Exception as exc:  # trimesh raises many types on corrupt input
            raise MeshReadError(f"{path}: cannot parse STL ({exc})") from exc
        if corners.size == 0:
            raise MeshReadError(f"{path}: STL file has no triangles")
        n_corners = corners.shape[0] * 3
        V, F = weld_corners(corners)
        return V, F, f"STL: welded {n_corners} triangle corners into {V.shape[0]} vertices"
    if suffix == ".ply":
        return (*_read_ply(path), None)
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError as exc:
        raise MeshReadError(f"{path}: cannot parse {suffix[1:].upper()} file (not a text file: {exc})") from exc
    reader = _parse_off if suffix == ".off" else _parse_obj
    V, polygons = reader(text, path)
    return V, polygons, None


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
    if not path.exists():
        raise MeshReadError(f"{path}: no such file")
    if not path.is_file():
        raise MeshReadError(f"{path}: not a regular file")
    if not os.access(path, os.R_OK):
        raise MeshReadError(f"{path}: file is not readable (permission denied)")
    if path.suffix.lower() not in READ_FORMATS:
        raise MeshReadError(f"{path}: unknown mesh format {path.suffix!r} (expected one of {READ_FORMATS})")
    if os.path.getsize(path) == 0:
        raise MeshReadError(f"{path}: empty file")
    V, polygons, note = _read_raw(path)
    if V.ndim != 2 or V.shape[0] == 0:
        raise MeshReadError(f"{path}: no vertices could be read")
    F, n_poly = _triangulate(polygons, path)
    if F.shape[0] == 0:
        raise MeshReadError(f"{path}: no faces could be read ({V.shape[0]} vertices)")
    notes = []
    if n_poly:
        notes.append(f"{n_poly} non-triangle faces fan-triangulated into {F.shape[0]} triangles")
    if note:
        notes.append(note)
    if not quiet:
        for msg in notes:
            warnings.warn(f"{path}: {msg}", MeshWarning, stacklevel=2)
    if not validate:
        return Mesh(V=V.astype(np.float64), F=F, name=path.stem, path=str(path))
    V, F, report = validate_mesh(V, F, source=str(path), quiet=quiet)
    report.triangulated_polygons = n_poly
    report.warnings[:0] = notes
    return Mesh(V=V, F=F, name=path.stem, path=str(path), report=report)


def _atomic_write(path, write) -> None:
    """Call ``write(fh)`` on a temporary file beside ``path``, then rename it to ``path``."""
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    try:
        with open(tmp, "wb") as fh:
            write(fh)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _checked(V, F):
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"expected V (n, 3) and F (m, 3), got {V.shape} and {F.shape}")
    return V, F


def write_off(path, V, F) -> None:
    """Write an OFF file with full float64 precision (``%.17g``)."""
    V, F = _checked(V, F)

    def write(fh):
        fh.write(f"OFF\n{V.shape[0]} {F.shape[0]} 0\n".encode())
        np.savetxt(fh, V, fmt="%.17g")
        np.savetxt(fh, np.hstack([np.full((F.shape[0], 1), 3), F]), fmt="%d")

    _atomic_write(path, write)


def write_obj(path, V, F) -> None:
    """Write a Wavefront OBJ file (``v`` lines with ``%.17g``, 1-based ``f`` lines)."""
    V, F = _checked(V, F)

    def write(fh):
        np.savetxt(fh, V, fmt="v %.17g %.17g %.17g")
        np.savetxt(fh, F + 1, fmt="f %d %d %d")

    _atomic_write(path, write)


def write_stl(path, V, F) -> None:
    """Write a binary STL file (float32 corners; vertex indices are not stored by the format)."""
    import trimesh

    V, F = _checked(V, F)
    data = trimesh.exchange.stl.export_stl(trimesh.Trimesh(V, F, process=False))
    _atomic_write(path, lambda fh: fh.write(data))


def write_ply(path, V, F, colors=None, quality=None) -> None:
    """Write an ASCII PLY file for viewers (lossless ``double`` coordinates).

    Args:
        V: (n, 3) vertex positions; F: (m, 3) faces.
        colors: optional (n, 3) or (n, 4) uint8 (or float in [0, 1]) per-vertex colours; written as
            ``red green blue alpha`` (alpha 255 when not given).
        quality: optional (n,) float per-vertex scalar, written as the ``quality`` property.
    """
    V, F = _checked(V, F)
    n = V.shape[0]
    columns, fmts, props = [V], ["%.17g"] * 3, ["double x", "double y", "double z"]
    if colors is not None:
        colors = np.asarray(colors)
        if colors.ndim != 2 or colors.shape[0] != n or colors.shape[1] not in (3, 4):
            raise ValueError(f"colors must have shape ({n}, 3) or ({n}, 4), got {colors.shape}")
        if colors.dtype.kind == "f":
            colors = np.round(np.clip(colors, 0.0, 1.0) * 255)
        colors = colors.astype(np.int64)
        if colors.shape[1] == 3:
            colors = np.hstack([colors, np.full((n, 1), 255)])
        columns.append(colors)
        fmts += ["%d"] * 4
        props += ["uchar red", "uchar green", "uchar blue", "uchar alpha"]
    if quality is not None:
        quality = np.asarray(quality, dtype=np.float64).reshape(-1)
        if quality.shape[0] != n:
            raise ValueError(f"quality has {quality.shape[0]} values, mesh has {n} vertices")
        columns.append(quality[:, None])
        fmts.append("%.9g")
        props.append("float quality")
    header = ["ply", "format ascii 1.0", "comment written by mmpartial", f"element vertex {n}"]
    header += [f"property {p}" for p in props]
    header += [f"element face {F.shape[0]}", "property list uchar int vertex_indices", "end_header"]

    def write(fh):
        fh.write(("\n".join(header) + "\n").encode())
        np.savetxt(fh, np.hstack(columns), fmt=" ".join(fmts))
        np.savetxt(fh, np.hstack([np.full((F.shape[0], 1), 3), F]), fmt="%d")

    _atomic_write(path, write)


WRITE_FORMATS = {".off": write_off, ".ply": write_ply, ".obj": write_obj, ".stl": write_stl}


def write_mesh(path, V, F, **kwargs) -> None:
    """Write by suffix: ``.off``, ``.ply``, ``.obj`` or ``.stl`` (keyword arguments go to :func:`write_ply`)."""
    suffix = Path(path).suffix.lower()
    if suffix not in WRITE_FORMATS:
        raise ValueError(f"{path}: can write {', '.join(WRITE_FORMATS)}, not {suffix!r}")
    if kwargs and suffix != ".ply":
        raise ValueError(f"{path}: colors/quality can only be written to .ply")
    WRITE_FORMATS[suffix](path, V, F, **kwargs)
