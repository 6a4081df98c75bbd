"""The operator bundle of a mesh and its verified on-disk cache.

Cheap operators (stiffness, mass, boundary, curvature, SI factor) are recomputed on demand;
expensive ones (eigenpairs, gradient operators) go through :class:`OperatorCache`: one ``.npz``
file per entry, named by a SHA-256 of the vertices, faces, the entry's kind and its parameters.
Each file also stores that key and a SHA-256 of its own arrays; on load both are re-checked, and an
entry that is stale (key mismatch), corrupt (unreadable, checksum mismatch) or malformed is
recomputed and rewritten, never trusted. Writes are atomic (temporary file, then rename).

The bundle's spectrum entries add to their parameters a fingerprint of the source of
:mod:`mmpartial.mesh`, :mod:`mmpartial.operators` and :mod:`mmpartial.spectra`, so entries made by
other code are misses, not hits. Entries of other kinds (``OperatorCache.get`` with any ``kind``)
must put everything their result depends on into ``params``.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from . import operators as ops
from .mesh import Mesh
from .spectra import generalized_eigs

CACHE_VERSION = 1


def source_fingerprint(*modules) -> str:
    """SHA-256 (first 16 hex digits) of the source files of ``modules``, in the order given: the code
    part of a cache key, so that entries made by other code are misses, not hits."""
    h = hashlib.sha256()
    for mod in modules:
        h.update(Path(mod.__file__).read_bytes())
    return h.hexdigest()[:16]


@functools.lru_cache(maxsize=1)
def implementation_fingerprint() -> str:
    """:func:`source_fingerprint` of the modules that compute cached spectra.

    It is part of the bundle's spectrum keys, so editing the operators or the solver invalidates
    old entries instead of silently serving results of other code.
    """
    from . import mesh, operators, spectra

    return source_fingerprint(mesh, operators, spectra)
METRICS = ("lbo", "si")
BOUNDARY_CONDITIONS = ("dirichlet", "neumann")


class CacheWarning(UserWarning):
    """A cache entry was stale or corrupt and has been recomputed."""


def mesh_hash(V: np.ndarray, F: np.ndarray) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(V, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(F, dtype=np.int64).tobytes())
    return h.hexdigest()


def _entry_key(mhash: str, kind: str, params: dict) -> str:
    text = json.dumps({"mesh": mhash, "kind": kind, "params": params, "v": CACHE_VERSION}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _arrays_checksum(arrays: dict) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def default_cache_dir() -> Path:
    """``$MMPARTIAL_CACHE`` or ``~/.cache/mmpartial``."""
    return Path(os.environ.get("MMPARTIAL_CACHE", Path.home() / ".cache" / "mmpartial"))


class OperatorCache:
    """A folder of verified ``.npz`` entries; see the module docstring."""

    def __init__(self, root=None):
        self.root = Path(root) if root is not None else default_cache_dir()
        self.root.mkdir(parents=True, exist_ok=True)
        self.hits = 0
        self.misses = 0

    def path(self, key: str) -> Path:
        return self.root / f"{key}.npz"

    def load(self, key: str):
        """The arrays of an entry, or None if absent, stale or corrupt (with a warning then)."""
        path = self.path(key)
        if not path.exists():
            return None
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
            stored_key = str(arrays.pop("__key__"))
            stored_sum = str(arrays.pop("__checksum__"))
        except Exception as exc:
            warnings.warn(f"{path}: unreadable cache entry ({exc!r}); recomputing", CacheWarning)
            return None
        if stored_key != key:
            warnings.warn(f"{path}: stale cache entry (key mismatch); recomputing", CacheWarning)
            return None
        if stored_sum != _arrays_checksum(arrays):
            warnings.warn(f"{path}: corrupt cache entry (checksum mismatch); recomputing", CacheWarning)
            return None
        return arrays

    def save(self, key: str, arrays: dict) -> None:
        payload = dict(arrays)
        payload["__key__"] = np.array(key)
        payload["__checksum__"] = np.array(_arrays_checksum(arrays))
        fd, tmp = tempfile.mkstemp(dir=self.root, suffix=".part")
        os.close(fd)
        try:
            with open(tmp, "wb") as fh:
                np.savez(fh, **payload)
            os.replace(tmp, self.path(key))
        finally:
            if os.path.exists(tmp):
                os.remove(tmp)

    def get(self, V, F, kind: str, params: dict, compute, validate=None) -> dict:
        """Entry for (mesh, kind, params): loaded and verified, or computed by ``compute()`` and saved.

        ``validate(arrays) -> bool`` may add content checks (shapes, finiteness).
        """
        key = _entry_key(mesh_hash(V, F), kind, params)
        arrays = self.load(key)
        if arrays is not None and (validate is None or validate(arrays)):
            self.hits += 1
            return arrays
        if arrays is not None:
            warnings.warn(f"{self.path(key)}: malformed cache entry; recomputing", CacheWarning)
        self.misses += 1
        arrays = compute()
        self.save(key, arrays)
        return arrays


@dataclass
class OperatorBundle:
    """Everything the pipeline needs about one mesh, for both metrics.

    Attributes:
        V (n, 3), F (m, 3); W (n, n) CSR stiffness; mass (n,) lumped mass (L^2);
        boundary (n,) bool; K (n,) Gaussian curvature (1/L^2); s (n,) SI conformal factor;
        mass_si (n,) SI mass ``s * mass``; alpha, eps the SI parameters.
    """

    V: np.ndarray
    F: np.ndarray
    W: sp.csr_matrix
    mass: np.ndarray
    boundary: np.ndarray
    K: np.ndarray
    s: np.ndarray
    mass_si: np.ndarray
    alpha: float
    eps: float
    cache: OperatorCache | None = None
    laplacian: str = "cotan"
    curvature_smoothing: float = 0.0
    _spectra: dict = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        return int(self.V.shape[0])

    def metric_mass(self, metric: str) -> np.ndarray:
        if metric not in METRICS:
            raise ValueError(f"metric must be one of {METRICS}, got {metric!r}")
        return self.mass if metric == "lbo" else self.mass_si

    def pinned(self, bc: str) -> np.ndarray:
        if bc not in BOUNDARY_CONDITIONS:
            raise ValueError(f"bc must be one of {BOUNDARY_CONDITIONS}, got {bc!r}")
        return self.boundary.copy() if bc == "dirichlet" else np.zeros(self.n, bool)

    def spectrum(self, k: int, metric: str = "lbo", bc: str = "dirichlet"):
        """(evals (k,), evecs (n, k)) of ``W phi = lambda M phi``, M the metric's mass; cached."""
        mass = self.metric_mass(metric)
        pinned = self.pinned(bc)
        key = (k, metric, bc)
        if key in self._spectra:
            return self._spectra[key]

        def compute():
            evals, evecs = generalized_eigs(self.W, mass, k, pinned=pinned)
            return {"evals": evals, "evecs": evecs}

        def valid(a):
            return (
                a.get("evals", np.zeros(0)).shape == (k,)
                and a.get("evecs", np.zeros(0)).shape == (self.n, k)
                and np.isfinite(a["evals"]).all()
                and np.isfinite(a["evecs"]).all()
                and not a["evecs"][pinned].any()
            )

        params = {"k": k, "metric": metric, "bc": bc, "laplacian": self.laplacian, "impl": implementation_fingerprint()}
        if metric == "si":
            params.update(alpha=self.alpha, eps=self.eps)
            if self.curvature_smoothing > 0:  # absent at 0: earlier entries stay valid
                params["curvature_smoothing"] = float(self.curvature_smoothing)
        if self.cache is None:
            arrays = compute()
        else:
            arrays = self.cache.get(self.V, self.F, "spectrum", params, compute, valid)
        self._spectra[key] = (arrays["evals"], arrays["evecs"])
        return self._spectra[key]


def operator_bundle(
    mesh: Mesh,
    alpha: float = ops.DEFAULT_ALPHA,
    eps: float = ops.DEFAULT_EPS,
    cache: OperatorCache | str | os.PathLike | None = None,
    laplacian: str = "cotan",
    curvature_smoothing: float = 0.0,
) -> OperatorBundle:
    """Build the :class:`OperatorBundle` of a validated mesh (spectra computed lazily).

    ``laplacian``: ``"cotan"`` (default; the paper's cotangent stiffness with barycentric mass) or
    ``"intrinsic"`` (:func:`mmpartial.operators.intrinsic_laplacian`, robust on meshes with slivers).
    ``curvature_smoothing``: diffuse K before the SI factor (:func:`mmpartial.operators.smoothed_curvature`;
    0: the paper's K).
    """
    if not curvature_smoothing >= 0:
        raise ValueError(f"curvature_smoothing must be >= 0, got {curvature_smoothing!r}")
    if laplacian not in ops.LAPLACIANS:
        raise ValueError(f"laplacian must be one of {ops.LAPLACIANS}, got {laplacian!r}")
    if cache is not None and not isinstance(cache, OperatorCache):
        cache = OperatorCache(cache)
    V, F = mesh.V, mesh.F
    if laplacian == "cotan":
        W, mass = ops.stiffness(V, F), ops.lumped_mass(V, F)
    else:
        W, mass = ops.intrinsic_laplacian(V, F)
    boundary = ops.boundary_vertices(F, V.shape[0])
    K = ops.smoothed_curvature(ops.gaussian_curvature(V, F, mass, boundary), W, mass, curvature_smoothing)
    s = ops.scale_invariant_factor(K, alpha, eps)
    return OperatorBundle(
        V=V, F=F, W=W, mass=mass, boundary=boundary, K=K, s=s, mass_si=s * mass,
        alpha=alpha, eps=eps, cache=cache, laplacian=laplacian, curvature_smoothing=float(curvature_smoothing),
    )
