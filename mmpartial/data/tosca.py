"""TOSCA high-resolution shapes, read from the ``.tar.xz`` archive or from a folder of mesh files.

The archive in ``shared/data/tosca/tosca_hires_76.tar.xz`` holds ``tosca/<class><pose>.off``: 76 of
the original 80 shapes, 8 classes (cat, centaur, david, dog, horse, michael, victoria, wolf); the 4
gorilla shapes are missing, so retrieval on this set has 8 classes, not 9.

An archive is unpacked once into a cache folder (``$MMPARTIAL_CACHE/tosca/<archive key>`` or a
folder given by the caller; xz cannot seek, so reading members one by one would decompress the
stream again for each) and the meshes are then read from there with :func:`mmpartial.io.read_mesh`
(vertex order kept). Members are checked before extraction: only regular files with a mesh suffix
and a plain name are written, never a path outside the target folder.

Class labels come from file names: the name without its trailing pose number (``michael12`` ->
``michael``).
"""
from __future__ import annotations

import hashlib
import os
import re
import tarfile
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..io import READ_FORMATS, read_mesh
from ..mesh import Mesh

ARCHIVE_SUFFIXES = (".tar.xz", ".tar.gz", ".tgz", ".tar.bz2", ".tar")
_NAME = re.compile(r"^(?P<cls>.*?)[_\-]?(?P<pose>\d+)$")


class ToscaError(ValueError):
    """A shape collection that cannot be read (missing, empty, unsafe archive member)."""


@dataclass
class Shape:
    """One labelled shape of a retrieval collection.

    Attributes:
        name: file stem, e.g. ``"cat3"``.
        cls: class label, e.g. ``"cat"``.
        mesh: the validated full-resolution :class:`~mmpartial.mesh.Mesh`.
    """

    name: str
    cls: str
    mesh: Mesh


def class_from_name(name: str) -> str:
    """Class label of a shape name: the stem without its trailing pose number.

    ``"michael12"`` -> ``"michael"``, ``"cat_3"`` -> ``"cat"``, ``"wolf"`` -> ``"wolf"``.
    """
    stem = Path(name).name
    for suffix in READ_FORMATS:
        if stem.lower().endswith(suffix):
            stem = stem[: -len(suffix)]
    m = _NAME.match(stem)
    if m is None or not m.group("cls"):
        return stem
    return m.group("cls")


def _natural_key(name: str):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


def is_archive(path) -> bool:
    return str(path).lower().endswith(ARCHIVE_SUFFIXES)


def _archive_key(path: Path) -> str:
    st = path.stat()
    text = f"{path.resolve()}|{st.st_size}|{int(st.st_mtime)}"
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def default_extract_dir(archive) -> Path:
    """Where :func:`extract_archive` unpacks ``archive`` by default."""
    from ..cache import default_cache_dir

    archive = Path(archive)
    return default_cache_dir() / "tosca" / f"{archive.name.split('.')[0]}-{_archive_key(archive)}"


def _mesh_members(tar: tarfile.TarFile, archive: Path) -> list[tarfile.TarInfo]:
    members = []
    for m in tar.getmembers():
        if not m.isfile() or not m.name.lower().endswith(READ_FORMATS):
            continue
        parts = Path(m.name).parts
        if Path(m.name).is_absolute() or ".." in parts:
            raise ToscaError(f"{archive}: unsafe member path {m.name!r}")
        members.append(m)
    if not members:
        raise ToscaError(f"{archive}: no mesh files ({', '.join(READ_FORMATS)}) in the archive")
    return members


def extract_archive(archive, dest=None) -> Path:
    """Unpack the mesh files of ``archive`` flat into ``dest`` (once; a marker file records it).

    Returns the folder holding the mesh files.
    """
    archive = Path(archive)
    if not archive.is_file():
        raise ToscaError(f"{archive}: no such archive")
    dest = Path(dest) if dest is not None else default_extract_dir(archive)
    marker = dest / ".extracted"
    if marker.exists():
        return dest
    dest.mkdir(parents=True, exist_ok=True)
    try:
        with tarfile.open(archive, "r:*") as tar:
            members = _mesh_members(tar, archive)
            names = [Path(m.name).name for m in members]
            if len(set(names)) != len(names):
                raise ToscaError(f"{archive}: two members share a file name; cannot unpack flat")
            for m, name in zip(members, names):
                src = tar.extractfile(m)
                fd, tmp = tempfile.mkstemp(dir=dest, suffix=".part")  # unique: safe if two processes unpack
                with os.fdopen(fd, "wb") as fh:
                    fh.write(src.read())
                os.replace(tmp, dest / name)
    except (tarfile.TarError, OSError, EOFError) as exc:
        raise ToscaError(f"{archive}: cannot read archive ({exc})") from exc
    marker.write_text("\n".join(sorted(names)) + "\n")
    return dest


def shape_folder(source, extract_dir=None) -> Path:
    """The folder of mesh files for ``source``: the folder itself, or an archive unpacked."""
    source = Path(source)
    if source.is_dir():
        return source
    if source.is_file() and is_archive(source):
        return extract_archive(source, extract_dir)
    raise ToscaError(f"{source}: neither a folder nor a {'/'.join(ARCHIVE_SUFFIXES)} archive")


def list_shapes(source, extract_dir=None) -> list[Path]:
    """Mesh files of a folder or archive, in natural name order (``cat2`` before ``cat10``)."""
    folder = shape_folder(source, extract_dir)
    paths = [p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in READ_FORMATS]
    if not paths:
        raise ToscaError(f"{folder}: no mesh files ({', '.join(READ_FORMATS)})")
    return sorted(paths, key=lambda p: _natural_key(p.name))


def load_shapes(source, names=None, extract_dir=None, labels=None, quiet=True) -> list[Shape]:
    """Read a labelled collection of shapes.

    Args:
        source: a folder of mesh files or an archive (e.g. ``tosca_hires_76.tar.xz``).
        names: optional list of stems to read (default: all), e.g. ``["wolf0", "cat3"]``.
        extract_dir: where an archive is unpacked (default :func:`default_extract_dir`).
        labels: optional ``{stem: class}``; default :func:`class_from_name`.
        quiet: keep mesh validation warnings in ``mesh.report``.

    Returns:
        list of :class:`Shape` in natural name order.
    """
    paths = list_shapes(source, extract_dir)
    by_stem = {p.stem: p for p in paths}
    if names is not None:
        missing = [n for n in names if n not in by_stem]
        if missing:
            raise ToscaError(f"{source}: no shape named {', '.join(missing)}")
        paths = [by_stem[n] for n in names]
    shapes = []
    for p in paths:
        if labels is not None:
            if p.stem not in labels:
                raise ToscaError(f"{p}: no label for shape {p.stem!r}")
            cls = labels[p.stem]
        else:
            cls = class_from_name(p.stem)
        shapes.append(Shape(name=p.stem, cls=cls, mesh=read_mesh(p, quiet=quiet)))
    return shapes


def load_tosca(archive, names=None, extract_dir=None) -> list[Shape]:
    """TOSCA shapes (76 in ``tosca_hires_76.tar.xz``, 8 classes, no gorilla); see :func:`load_shapes`."""
    return load_shapes(archive, names=names, extract_dir=extract_dir)
