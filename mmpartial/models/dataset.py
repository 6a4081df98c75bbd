"""Pairs at the network's working resolution, with every operator precomputed and cached.

For each :class:`mmpartial.data.Sample`: the full shape is decimated to about ``n_full`` vertices
(once per full shape: SHREC'16 has 8) and the partial to about ``n_partial``; the masks go to the
coarse meshes with :mod:`mmpartial.decimate`; the network operators come from
:func:`mmpartial.models.geometry.mesh_operators` through the :class:`mmpartial.cache.OperatorCache`.

Normalisation (the same for any unit): both shapes of a pair are scaled by ``c = 1/sqrt(area of the
coarse full shape)``, so the full shape has unit area and the partial keeps its relative size; xyz is
centred on each shape's area-weighted centroid. The scale is applied analytically to the cached
operators (:func:`mmpartial.models.geometry.rescale`). With ``DataSettings.prescale`` (the default of
models trained since the partiality engine) both shapes are first scaled so that the *original* full
shape has unit area, *before* decimation: quadric decimation is not scale-equivariant, so without it
the working meshes, and the network's output, depend on the file's units.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import torch
from tqdm import tqdm

from ..decimate import Decimation, SurfaceMap, decimate
from ..mesh import Mesh
from ..operators import face_areas, lumped_mass
from .geometry import mesh_operators, rescale
from .overlap import SHAPE_INPUTS

DECIMATION_KIND = "models.decimation"
INT_INPUTS = ("grad_rows", "grad_cols", "samples", "knn")


@dataclass
class DataSettings:
    """Working resolution and operator sizes (all in the config's ``data`` section). ``resample``: a
    mesh with fewer vertices than its working resolution is midpoint-subdivided and quadric-decimated
    to it (:func:`mmpartial.decimate.decimate` ``resample``), so that the network sees every mesh at
    the resolution it was trained at; else such a mesh is used as it is. Off: on the 104 validation
    pairs at 10 % of their vertices it raised the default pipeline by 0.008 where its rule asked 0.01
    (``experiments/network_density.py``, ``reports/eval/nested/network_density.json``)."""

    n_full: int = 2500
    n_partial: int = 1500
    k: int = 96
    n_samples: int = 384
    prescale: bool = False
    resample: bool = False


def working_scale(full: Mesh, settings: DataSettings) -> float:
    """The factor applied to both shapes before decimation: ``1/sqrt(area(full))`` with ``prescale``, else 1."""
    if not settings.prescale:
        return 1.0
    area = float(face_areas(full.V, full.F).sum())
    if not area > 0:
        raise ValueError(f"{full.path or full.name}: the full shape has zero area")
    return 1.0 / np.sqrt(area)


def scaled(mesh: Mesh, c: float) -> Mesh:
    """``mesh`` with its vertices multiplied by ``c`` (the same object when ``c == 1``)."""
    return mesh if c == 1.0 else dataclasses.replace(mesh, V=mesh.V * c)


def _map_arrays(m: SurfaceMap, prefix: str) -> dict:
    return {f"{prefix}_faces": m.faces, f"{prefix}_weights": m.weights, f"{prefix}_distance": m.distance}


def cached_decimation(mesh: Mesh, n_vertices: int, cache=None, resample: bool = False) -> Decimation:
    """:func:`mmpartial.decimate.decimate`, its coarse mesh and maps stored in the operator cache."""

    def compute():
        d = decimate(mesh, n_vertices=n_vertices, resample=resample)
        return {"V": d.coarse.V, "F": d.coarse.F, **_map_arrays(d.to_coarse, "to_coarse"),
                **_map_arrays(d.to_fine, "to_fine")}

    if cache is None:
        a = compute()
    else:
        params = {"n_vertices": int(n_vertices), **({"resample": True} if resample else {})}
        a = cache.get(mesh.V, mesh.F, DECIMATION_KIND, params, compute,
                      lambda a: "V" in a and a["to_coarse_faces"].shape == (mesh.n_vertices,))
    coarse = mesh if a["V"].shape == mesh.V.shape and np.array_equal(a["V"], mesh.V) else \
        Mesh.from_arrays(a["V"], a["F"], name=f"{mesh.name}_dec{n_vertices}", quiet=True)
    return Decimation(
        coarse=coarse,
        to_coarse=SurfaceMap(a["to_coarse_faces"], a["to_coarse_weights"], a["to_coarse_distance"], coarse.F),
        to_fine=SurfaceMap(a["to_fine_faces"], a["to_fine_weights"], a["to_fine_distance"], mesh.F),
    )


def shape_tensors(mesh: Mesh, ops: dict, scale: float, suffix: str) -> dict:
    """Network inputs of one shape (keys ``<name><suffix>`` for :data:`SHAPE_INPUTS`), float32/int64."""
    ops = rescale(ops, scale)
    V = mesh.V * scale
    V = V - (ops["mass"][:, None] * V).sum(0) / ops["mass"].sum()
    arrays = dict(ops, xyz=V)
    out = {}
    for name in SHAPE_INPUTS:
        dtype = torch.int64 if name in INT_INPUTS else torch.float32
        out[name + suffix] = torch.as_tensor(np.ascontiguousarray(arrays[name])).to(dtype)
    return out


@dataclass
class WorkingPair:
    """A pair at the network's working resolution: dec_p / dec_f the decimations of the (scaled)
    partial and full shapes, tensors the network inputs (:data:`SHAPE_INPUTS`, suffixes ``_p`` / ``_f``),
    c the prescale factor (:func:`working_scale`) applied before decimation."""

    dec_p: Decimation
    dec_f: Decimation
    tensors: dict
    c: float

    def coarse_full(self) -> Mesh:
        """The decimated full shape in the input's units."""
        return scaled(self.dec_f.coarse, 1.0 / self.c)

    def coarse_partial(self) -> Mesh:
        return scaled(self.dec_p.coarse, 1.0 / self.c)


def working_full(full: Mesh, settings: DataSettings, cache=None) -> tuple:
    """(decimation, operators, c) of a full shape at working resolution (shared by its pairs)."""
    c = working_scale(full, settings)
    dec = cached_decimation(scaled(full, c), settings.n_full, cache, settings.resample)
    return dec, mesh_operators(dec.coarse, settings.k, settings.n_samples, cache), c


def working_pair(partial: Mesh, full: Mesh, settings: DataSettings, cache=None, full_work=None) -> WorkingPair:
    """The one path from a pair of meshes to network inputs, for training and inference alike.

    ``full_work``: the full shape's :func:`working_full` when already computed (training reuses
    it across the pairs of one full shape). Both shapes are scaled by ``c`` (prescale), decimated,
    their operators computed (cached), then scaled by ``1/sqrt(area of the coarse full shape)``.
    """
    dec_f, ops_f, c = full_work if full_work is not None else working_full(full, settings, cache)
    dec_p = cached_decimation(scaled(partial, c), settings.n_partial, cache, settings.resample)
    ops_p = mesh_operators(dec_p.coarse, settings.k, settings.n_samples, cache)
    scale = 1.0 / np.sqrt(ops_f["mass"].sum())
    tensors = {**shape_tensors(dec_p.coarse, ops_p, scale, "_p"), **shape_tensors(dec_f.coarse, ops_f, scale, "_f")}
    return WorkingPair(dec_p, dec_f, tensors, c)


class PairDataset(torch.utils.data.Dataset):
    """Working-resolution pairs as dicts of tensors (one pair per item; use ``batch_size=None``).

    Each item holds the :data:`SHAPE_INPUTS` of the partial (``_p``) and full (``_f``) coarse shapes,
    the targets ``target_p`` / ``target_f`` (float 0/1 at working resolution), ``corr`` (n_p,) the coarse
    full vertex matched to each coarse partial vertex (-1: none), and, to score on the
    original full shape, ``fine_idx`` (n_fine, 3) coarse vertices and ``fine_w`` (n_fine, 3) weights
    of each original full vertex, ``fine_mass`` (n_fine,) and ``fine_gt`` (n_fine,) bool (and ``fine_gt_sym``, the symmetric ground
    truth, when the sample has one), plus
    ``index``. ``names[i]`` and ``classes[i]`` label item ``i``.
    """

    def __init__(self, samples, settings: DataSettings, cache=None, progress: bool = False, desc="operators",
                 jobs: int = 1):
        """``jobs`` > 1: the items are built in that many processes (a :class:`torch.utils.data.DataLoader`
        over the samples, in order; the same items as ``jobs=1``)."""
        self.settings = settings
        self.names = [s.name for s in samples]
        self.classes = [s.cls for s in samples]
        if int(jobs) > 1 and len(samples) > 1:
            loader = torch.utils.data.DataLoader(_Build(samples, settings, cache), batch_size=None,
                                                 num_workers=int(jobs))
            it = tqdm(loader, total=len(samples), desc=desc, disable=not progress, dynamic_ncols=True)
            # copies out of the workers' shared memory: one open file per shared tensor otherwise
            self.items = [{k: v.clone() for k, v in item.items()} for item in it]
            return
        self.items = []
        full_cache = {}
        it = tqdm(samples, desc=desc, disable=not progress, dynamic_ncols=True)
        for i, s in enumerate(it):
            key = id(s.full)
            if key not in full_cache:
                full_cache[key] = working_full(s.full, settings, cache)
            self.items.append(self._item(i, s, working_pair(s.partial, s.full, settings, cache, full_cache[key])))

    @staticmethod
    def _item(i, s, w: WorkingPair) -> dict:
        dec_p, dec_f = w.dec_p, w.dec_f
        item = {"index": torch.tensor(i), **w.tensors}
        item["target_p"] = torch.as_tensor(dec_p.mask_to_coarse(s.gt_partial), dtype=torch.float32)
        item["target_f"] = torch.as_tensor(dec_f.mask_to_coarse(s.gt_full), dtype=torch.float32)
        # coarse partial vertex -> nearest fine partial vertex -> matched fine full vertex -> nearest coarse
        fine_p = dec_p.to_fine.nearest_vertex
        c = s.corr[fine_p]
        item["corr"] = torch.as_tensor(np.where(c >= 0, dec_f.to_coarse.nearest_vertex[np.maximum(c, 0)], -1),
                                       dtype=torch.int64)
        m = dec_f.to_coarse
        item["fine_idx"] = torch.as_tensor(m.target_F[m.faces], dtype=torch.int64)
        item["fine_w"] = torch.as_tensor(m.weights, dtype=torch.float32)
        item["fine_mass"] = torch.as_tensor(lumped_mass(s.full.V, s.full.F), dtype=torch.float32)
        item["fine_gt"] = torch.as_tensor(s.gt_full, dtype=torch.bool)
        if s.gt_full_sym is not None:
            item["fine_gt_sym"] = torch.as_tensor(s.gt_full_sym, dtype=torch.bool)
        return item

    def __len__(self):
        return len(self.items)

    def __getitem__(self, i):
        return self.items[i]


class _Build(torch.utils.data.Dataset):
    """Item ``i`` of a :class:`PairDataset` of ``samples``, built on demand (its parallel construction)."""

    def __init__(self, samples, settings: DataSettings, cache):
        self.samples, self.settings, self.cache = samples, settings, cache

    def __len__(self):
        return len(self.samples)

    def __getitem__(self, i):
        s = self.samples[i]
        return PairDataset._item(i, s, working_pair(s.partial, s.full, self.settings, self.cache))


def to_fine(prob_coarse: torch.Tensor, fine_idx: torch.Tensor, fine_w: torch.Tensor) -> torch.Tensor:
    """Coarse per-vertex values (n_coarse,) -> original full vertices (n_fine,) by barycentric weights."""
    return (prob_coarse[fine_idx] * fine_w).sum(dim=1)
