"""The generic pair format of DPFM-style benchmarks.

A folder holds ``shapes/*.off`` and ``maps/<partial>_<full>.map``: a text file with one integer
per line, one line per partial vertex: the 0-based full-shape vertex matched to that partial
vertex, ``-1`` for none. The ground-truth region on the full shape is derived from the map as for
SHREC'16 (:func:`mmpartial.data.groundtruth.region_from_vertex_map`: the image of the partial's
fully matched triangles); ``gt_partial`` is ``corr >= 0``. A sample's class is its full shape's
name; its fold follows the SHREC'16 protocol when its name is a SHREC'16 cuts name.

Map names are split at the underscore where both halves name files in ``shapes/`` (names may
contain underscores themselves); an ambiguous or unmatched name is an error.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io import read_mesh, write_off
from ..mesh import Mesh
from . import Sample
from .folds import fold_of
from .groundtruth import region_from_vertex_map


class PairFormatError(ValueError):
    """A pair-format folder or file that is missing or inconsistent."""


def split_map_name(stem: str, shape_names) -> tuple[str, str]:
    """``"cuts_dog_shape_1_dog"`` -> ``("cuts_dog_shape_1", "dog")`` given the shape names."""
    shape_names = set(shape_names)
    parts = stem.split("_")
    cands = [("_".join(parts[:i]), "_".join(parts[i:])) for i in range(1, len(parts))]
    hits = [c for c in cands if c[0] in shape_names and c[1] in shape_names]
    if len(hits) != 1:
        what = "no split" if not hits else f"{len(hits)} splits ({hits})"
        raise PairFormatError(f"map {stem!r}: {what} into <partial>_<full> names of shapes/*.off")
    return hits[0]


def read_map(path, n_partial: int, n_full: int) -> np.ndarray:
    """(n_partial,) int64 full vertex ids (-1 = none) from a ``.map`` file, checked."""
    path = Path(path)
    try:
        vals = np.array(path.read_text().split(), dtype=np.float64)
    except ValueError as exc:
        raise PairFormatError(f"{path}: not a list of integers ({exc})") from exc
    if vals.size != n_partial:
        raise PairFormatError(f"{path}: {vals.size} entries, the partial shape has {n_partial} vertices")
    if not np.all(vals == np.round(vals)):
        raise PairFormatError(f"{path}: entries must be integers")
    corr = vals.astype(np.int64)
    bad = np.flatnonzero((corr < -1) | (corr >= n_full))
    if bad.size:
        raise PairFormatError(f"{path}: line {bad[0] + 1} = {corr[bad[0]]} is not in [-1, {n_full - 1}]")
    return corr


def list_pairs(root) -> list[tuple[str, str]]:
    """Sorted ``(partial, full)`` names of the maps under ``root/maps``."""
    root = Path(root)
    if not (root / "shapes").is_dir() or not (root / "maps").is_dir():
        raise PairFormatError(f"{root}: expected shapes/ and maps/ folders")
    shapes = [p.stem for p in (root / "shapes").glob("*.off")]
    return sorted(split_map_name(p.stem, shapes) for p in (root / "maps").glob("*.map"))


def load_pairs(root, pairs=None, progress: bool = False) -> list[Sample]:
    """Samples of a pair-format folder.

    Args:
        root: folder with ``shapes/`` and ``maps/``.
        pairs: ``(partial, full)`` names (default: every map, sorted).

    Returns:
        list of :class:`~mmpartial.data.Sample`; samples sharing a full shape share its Mesh.
    """
    root = Path(root)
    pairs = list_pairs(root) if pairs is None else [tuple(p) for p in pairs]
    meshes: dict[str, Mesh] = {}

    def mesh(name):
        if name not in meshes:
            meshes[name] = read_mesh(root / "shapes" / f"{name}.off", quiet=True)
        return meshes[name]

    it = pairs
    if progress:
        from tqdm import tqdm

        it = tqdm(pairs, desc="pairs")
    out = []
    for pname, fname in it:
        partial, full = mesh(pname), mesh(fname)
        corr = read_map(root / "maps" / f"{pname}_{fname}.map", partial.n_vertices, full.n_vertices)
        try:
            fold = fold_of(pname)
        except ValueError:
            fold = None
        out.append(Sample(name=pname, cls=fname, partial=partial, full=full,
                          gt_full=region_from_vertex_map(full, partial.F, corr), gt_partial=corr >= 0,
                          corr=corr, fold=fold))
    return out


def write_pairs(root, samples, full_names=None) -> list[Path]:
    """Write samples in the pair format (each full shape once). Returns the map paths.

    Args:
        full_names: name per sample for its full shape (default ``sample.full.name``).
    """
    root = Path(root)
    (root / "shapes").mkdir(parents=True, exist_ok=True)
    (root / "maps").mkdir(parents=True, exist_ok=True)
    written, paths = set(), []
    for k, s in enumerate(samples):
        fname = full_names[k] if full_names is not None else s.full.name
        if s.name == fname:
            raise PairFormatError(f"{s.name}: partial and full shapes need different names")
        if fname not in written:
            write_off(root / "shapes" / f"{fname}.off", s.full.V, s.full.F)
            written.add(fname)
        write_off(root / "shapes" / f"{s.name}.off", s.partial.V, s.partial.F)
        path = root / "maps" / f"{s.name}_{fname}.map"
        corr = np.where(s.gt_partial, s.corr, -1)
        tmp = path.with_name(path.name + ".part")
        np.savetxt(tmp, corr.reshape(-1, 1), fmt="%d")
        tmp.replace(path)
        paths.append(path)
    return paths
