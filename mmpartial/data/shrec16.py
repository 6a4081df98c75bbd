"""SHREC'16 Partial Matching of Deformable Shapes, CUTS training set, in its original layout.

``root`` holds ``cuts/cuts_<class>_shape_<i>.off`` with ``.baryc_gt`` and ``.baryc_gt_sym``
(one row ``t w1 w2 w3`` per partial vertex; ``t`` is a **1-based** triangle index into
``null/<class>.off``) and ``null/<class>.off`` (the 8 full shapes). Full shapes are read once per
call and shared between the samples of a class. The ground-truth region is
:func:`mmpartial.data.groundtruth.region_from_barycentric`; ``corr`` is the full vertex of largest
barycentric weight (0-based), as in the DPFM preprocessing of this data set.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io import read_mesh
from ..mesh import Mesh
from . import Sample
from .folds import fold_of
from .groundtruth import corr_from_barycentric, region_from_barycentric

CLASSES = ("cat", "centaur", "david", "dog", "horse", "michael", "victoria", "wolf")
_NAME = re.compile(r"^cuts_([a-z]+)_shape_(\d+)$")


class DataError(ValueError):
    """A data file that is missing or inconsistent (message names the file and what is wrong)."""


def parse_name(name: str) -> tuple[str, int]:
    """``"cuts_dog_shape_12"`` -> ``("dog", 12)``."""
    m = _NAME.match(name)
    if not m:
        raise ValueError(f"{name!r} is not a SHREC'16 cuts name (cuts_<class>_shape_<i>)")
    return m.group(1), int(m.group(2))


def _check_root(root) -> Path:
    root = Path(root)
    if not (root / "cuts").is_dir() or not (root / "null").is_dir():
        raise DataError(f"{root}: expected the SHREC'16 folder holding cuts/ and null/")
    return root


def list_cuts(root) -> list[str]:
    """Sorted names ``cuts_<class>_shape_<i>`` of the partial shapes under ``root/cuts``
    (sorted by class, then by the integer i)."""
    root = _check_root(root)
    names = [p.stem for p in (root / "cuts").glob("cuts_*_shape_*.off") if _NAME.match(p.stem)]
    return sorted(names, key=parse_name)


@dataclass
class BarycentricGT:
    """A parsed ``.baryc_gt`` file: tri (k,) 0-based full triangle, weights (k, 3)."""

    tri: np.ndarray
    weights: np.ndarray


def read_baryc(path, n_partial: int, n_full_faces: int) -> BarycentricGT:
    """Read a ``.baryc_gt`` / ``.baryc_gt_sym`` file and check it against the meshes.

    Raises:
        DataError: missing file, wrong row count or column count, triangle index outside
            ``[1, n_full_faces]``, weights that are negative or do not sum to 1.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: no such file")
    data = np.array(path.read_text().split(), dtype=np.float64)
    if data.size % 4:
        raise DataError(f"{path}: {data.size} numbers, not rows of 4 (t w1 w2 w3)")
    data = data.reshape(-1, 4)
    if data.shape[0] != n_partial:
        raise DataError(f"{path}: {data.shape[0]} rows, the partial shape has {n_partial} vertices")
    t = data[:, 0]
    if not np.all(t == np.round(t)):
        raise DataError(f"{path}: triangle indices must be integers")
    t = t.astype(np.int64)
    bad = np.flatnonzero((t < 1) | (t > n_full_faces))
    if bad.size:
        raise DataError(f"{path}: row {bad[0] + 1} has triangle {t[bad[0]]}, outside [1, {n_full_faces}] (1-based)")
    w = data[:, 1:]
    if (w < -1e-6).any() or np.abs(w.sum(axis=1) - 1).max() > 1e-4:
        row = int(np.argmax(np.abs(w.sum(axis=1) - 1) + (w < -1e-6).any(axis=1)))
        raise DataError(f"{path}: row {row + 1} weights {w[row].tolist()} are not barycentric")
    w = np.clip(w, 0, None)
    return BarycentricGT(tri=t - 1, weights=w / w.sum(axis=1, keepdims=True))


def read_full(root, cls: str) -> Mesh:
    """The full shape ``null/<cls>.off`` (validation warnings kept in its report)."""
    return read_mesh(_check_root(root) / "null" / f"{cls}.off", quiet=True)


def read_file_faces(path) -> np.ndarray:
    """(m, 3) faces exactly as in the file, before validation removes any (duplicated faces on
    ``cat.off``): the ground truth's triangle indices refer to these. Vertices are never
    re-indexed by validation, so these faces index the validated mesh's ``V``."""
    return read_mesh(path, validate=False, quiet=True).F


def read_partial_gt(root, name: str, file_F: np.ndarray):
    """The partial mesh of ``name`` and its ground-truth points on the full shape.

    Args:
        file_F: the full shape's faces as in its file (:func:`read_file_faces`).

    Returns:
        ``(partial, gt, sym)``: Mesh, :class:`BarycentricGT`, and the symmetric one (or None).
    """
    root = _check_root(root)
    partial = read_mesh(root / "cuts" / f"{name}.off", quiet=True)
    gt = read_baryc(root / "cuts" / f"{name}.baryc_gt", partial.n_vertices, file_F.shape[0])
    sym_path = root / "cuts" / f"{name}.baryc_gt_sym"
    sym = read_baryc(sym_path, partial.n_vertices, file_F.shape[0]) if sym_path.is_file() else None
    return partial, gt, sym


GT_VERSION = 1  # bump when the ground-truth construction changes (invalidates cached regions)


def _regions(full: Mesh, file_F, partial: Mesh, gt, sym) -> dict:
    out = {"gt_full": region_from_barycentric(full, partial.F, gt.tri, gt.weights, file_F=file_F),
           "corr": corr_from_barycentric(file_F, gt.tri, gt.weights)}
    if sym is not None:
        out["gt_full_sym"] = region_from_barycentric(full, partial.F, sym.tri, sym.weights, file_F=file_F)
    return out


def _cached_regions(cache, full, file_F, partial, gt, sym) -> dict:
    """:func:`_regions` through an :class:`~mmpartial.cache.OperatorCache` (keyed by both meshes,
    the ground-truth arrays and :data:`GT_VERSION`)."""
    import hashlib

    from ..cache import OperatorCache, mesh_hash

    if not isinstance(cache, OperatorCache):
        cache = OperatorCache(cache)
    h = hashlib.sha256()
    for a in (gt.tri, gt.weights) + (() if sym is None else (sym.tri, sym.weights)):
        h.update(np.ascontiguousarray(a).tobytes())
    params = {"full": mesh_hash(full.V, file_F), "gt": h.hexdigest(), "sym": sym is not None, "v": GT_VERSION}

    def valid(a):
        ok = a["gt_full"].shape == (full.n_vertices,) and a["corr"].shape == (partial.n_vertices,)
        return ok and (sym is None or a.get("gt_full_sym", np.zeros(0)).shape == (full.n_vertices,))

    return cache.get(partial.V, partial.F, "shrec16_gt", params, lambda: _regions(full, file_F, partial, gt, sym), valid)


def _make_sample(root: Path, name: str, full: Mesh, file_F: np.ndarray, cache=None) -> Sample:
    cls, _ = parse_name(name)
    partial, gt, sym = read_partial_gt(root, name, file_F)
    if cache is None:
        r = _regions(full, file_F, partial, gt, sym)
    else:
        r = _cached_regions(cache, full, file_F, partial, gt, sym)
    return Sample(
        name=name, cls=cls, partial=partial, full=full, gt_full=r["gt_full"].astype(bool),
        gt_partial=np.ones(partial.n_vertices, bool), corr=r["corr"].astype(np.int64),
        gt_full_sym=r["gt_full_sym"].astype(bool) if "gt_full_sym" in r else None, fold=fold_of(name),
    )


def load_shrec16(root, names=None, progress: bool = False, decimate: float | None = None,
                 cache=None) -> list[Sample]:
    """Load SHREC'16 cuts samples.

    Args:
        root: the folder holding ``cuts/`` and ``null/`` (e.g. ``../shared/data/shrec16``).
        names: which samples (default: all of :func:`list_cuts`), in the order given.
        progress: show a tqdm progress bar.
        decimate: optional vertex fraction in (0, 1): return
            :func:`mmpartial.data.decimated.decimated_sample` variants.
        cache: optional :class:`~mmpartial.cache.OperatorCache` or folder: ground-truth regions
            are stored there (verified on load) instead of recomputed (~0.4 s per cut).

    Returns:
        list of :class:`~mmpartial.data.Sample`; samples of one class share one ``full`` Mesh.
    """
    root = _check_root(root)
    names = list_cuts(root) if names is None else list(names)
    for name in names:
        if not (root / "cuts" / f"{name}.off").is_file():
            raise DataError(f"{root / 'cuts' / (name + '.off')}: no such file")
    fulls: dict[str, tuple[Mesh, np.ndarray]] = {}
    it = names
    if progress:
        from tqdm import tqdm

        it = tqdm(names, desc="shrec16")
    out = []
    for name in it:
        cls, _ = parse_name(name)
        if cls not in fulls:
            fulls[cls] = (read_full(root, cls), read_file_faces(root / "null" / f"{cls}.off"))
        out.append(_make_sample(root, name, *fulls[cls], cache=cache))
    if decimate is not None:
        from .decimated import decimated_samples

        out = decimated_samples(out, decimate)
    return out


def load_sample(root, name: str, cache=None) -> Sample:
    """One sample by name (reads its full shape)."""
    return load_shrec16(root, [name], cache=cache)[0]
