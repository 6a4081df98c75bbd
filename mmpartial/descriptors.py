"""Multi-metric shape descriptors (paper §3-4); their retrieval scores are
:mod:`mmpartial.retrieval_scores`, the TOSCA study and ``mmpartial retrieval`` :mod:`mmpartial.retrieval_study`.

A shape is described by the leading eigenvalues of its Laplace-Beltrami operator (LBO) and of its
scale-invariant LBO (SI-LBO, metric ``g~ = s g``, ``s = (sqrt(eps + K^2))^alpha``), each truncated
spectrum divided by its L2 norm (ShapeDNA-style), and the two concatenated: the *dual spectrum*
(§4.1). The *self functional map* ``C_ij = <phi_i, phi~_j>_g`` relates the two eigenbases (§4.2).

Conventions (decisions documented in docs/descriptors.md):

* Boundary condition: Neumann (ShapeDNA's; TOSCA shapes are closed, and Neumann does not pin the
  rims of the few small holes). Its first eigenvalue is 0 (the constants) and carries no
  information, so :func:`normalised_spectrum` drops it: ``k + 1`` pairs are solved and the ``k``
  non-zero eigenvalues are kept. With Dirichlet nothing is dropped.
* Normalisation: each truncated spectrum is divided by its L2 norm, so a descriptor is a unit
  vector in R^k and the dual spectrum lies in R^2k with norm sqrt(2). This removes global scale
  from the LBO part (eigenvalues scale as 1/c^2 under V -> c V); the SI part is scale invariant
  before normalisation only at alpha = 1 (up to eps).
* Distances: Euclidean between descriptor vectors (for the dual spectrum
  ``d^2 = d_lbo^2 + d_si^2``); Frobenius between self functional maps.
* Sign ambiguity of eigenvectors: each ``phi_i`` and ``phi~_j`` is defined up to sign, which flips
  row i or column j of C; the descriptor is ``|C|`` (entrywise absolute value), invariant to all
  sign flips. It is *not* invariant to rotations inside repeated eigenspaces (symmetric shapes).
* Efficiency over alpha: ``W``, the mass and K do not depend on alpha; only the SI mass
  ``s * mass`` does, so one :class:`SpectralShape` per mesh builds them once and only the SI
  eigenproblem is solved per alpha (eigenvalues cached per alpha in the operator cache).
* Decimation (optional, off by default): big meshes can be quadric-decimated (fast-simplification,
  the same decimation as :func:`mmpartial.decimate.decimate`, without the transfer maps, which a
  global descriptor does not need) to ``n_vertices``; the decimated mesh is cached. On TOSCA,
  decimating to 5000 vertices moves descriptors by a sizeable fraction of the intra-class spread
  and changes the scores (bench/results/descriptors.json), so the default is full resolution.
"""
from __future__ import annotations

import dataclasses
import logging
import time

import numpy as np

from .cache import OperatorCache, operator_bundle
from .mesh import Mesh
from .operators import DEFAULT_ALPHA, DEFAULT_EPS, scale_invariant_factor
from .spectra import generalized_eigs

log = logging.getLogger(__name__)
DEFAULT_K = 20
DEFAULT_N_VERTICES = None  # full resolution: decimation measurably moves TOSCA descriptors (docs)
PREVIEW_N_VERTICES = 5000  # the fast option: ~7x fewer vertices on TOSCA, different SI scores
DESCRIPTOR_KINDS = ("lbo", "si", "both")
BOUNDARY_CONDITIONS = ("neumann", "dirichlet")


# ---------------------------------------------------------------------------------------------
# spectra and descriptors of one mesh


def _as_cache(cache) -> OperatorCache | None:
    if cache is None or isinstance(cache, OperatorCache):
        return cache
    return OperatorCache(cache)


def _check_k(k: int) -> int:
    if int(k) != k or k < 1:
        raise ValueError(f"k must be a positive integer, got {k!r}")
    return int(k)


def _check_bc(bc: str) -> str:
    if bc not in BOUNDARY_CONDITIONS:
        raise ValueError(f"bc must be one of {BOUNDARY_CONDITIONS}, got {bc!r}")
    return bc


def n_solved(k: int, bc: str) -> int:
    """Eigenpairs solved for a k-value descriptor: k + 1 with Neumann (the zero one is dropped)."""
    return k + 1 if bc == "neumann" else k


def normalised_spectrum(evals: np.ndarray, bc: str = "neumann") -> np.ndarray:
    """ShapeDNA-style descriptor of an ascending spectrum: drop the Neumann zero, divide by L2 norm.

    Args:
        evals: (k + 1,) with Neumann, (k,) with Dirichlet, ascending.
    Returns:
        (k,) unit vector (dimensionless).
    """
    evals = np.asarray(evals, dtype=np.float64)
    kept = evals[1:] if _check_bc(bc) == "neumann" else evals
    norm = np.linalg.norm(kept)
    if kept.size == 0 or not np.isfinite(norm) or norm <= 0:
        raise ValueError(f"cannot normalise spectrum {evals[:5]}... (norm {norm})")
    return kept / norm


def coarse_mesh(mesh: Mesh, n_vertices: int | None = PREVIEW_N_VERTICES, cache=None) -> Mesh:
    """``mesh`` quadric-decimated to about ``n_vertices`` (itself if not larger, or if None).

    The decimated arrays are cached (kind ``"decimated"``) under the full mesh's hash.
    """
    if n_vertices is None or mesh.n_vertices <= n_vertices:
        return mesh
    if n_vertices < 100:
        raise ValueError(f"n_vertices={n_vertices} is too coarse for a spectral descriptor")
    import fast_simplification

    def compute():
        Vd, Fd = fast_simplification.simplify(mesh.V, mesh.F, target_reduction=1.0 - n_vertices / mesh.n_vertices)
        return {"V": np.asarray(Vd, np.float64), "F": np.asarray(Fd, np.int64)}

    cache = _as_cache(cache)
    if cache is None:
        arrays = compute()
    else:
        arrays = cache.get(mesh.V, mesh.F, "decimated", {"n_vertices": int(n_vertices)}, compute,
                           lambda a: a["V"].ndim == 2 and a["F"].ndim == 2)
    return Mesh.from_arrays(arrays["V"], arrays["F"], name=f"{mesh.name}_dec{n_vertices}", quiet=True)


class SpectralShape:
    """The alpha-independent operators of one mesh (W, mass, K) and its spectra for any alpha.

    Args:
        mesh: a validated :class:`~mmpartial.mesh.Mesh` (decimate first if wanted).
        eps: SI metric regulariser.
        cache: an :class:`~mmpartial.cache.OperatorCache`, a folder, or None.
    """

    def __init__(self, mesh: Mesh, eps: float = DEFAULT_EPS, cache=None):
        self.mesh = mesh
        self.eps = float(eps)
        self.cache = _as_cache(cache)
        # alpha only enters s and mass_si, which are rebuilt per alpha by bundle()
        self._base = operator_bundle(mesh, alpha=0.0, eps=self.eps, cache=self.cache)
        self._bundles = {}

    @property
    def n(self) -> int:
        return self.mesh.n_vertices

    def bundle(self, alpha: float):
        """The :class:`~mmpartial.cache.OperatorBundle` at ``alpha`` (shares W, mass, K)."""
        alpha = float(alpha)
        if alpha not in self._bundles:
            s = scale_invariant_factor(self._base.K, alpha, self.eps)
            self._bundles[alpha] = dataclasses.replace(
                self._base, s=s, mass_si=s * self._base.mass, alpha=alpha, _spectra={}
            )
        return self._bundles[alpha]

    def eigenvalues(self, n_pairs: int, metric: str, alpha: float = DEFAULT_ALPHA, bc: str = "neumann"):
        """(n_pairs,) ascending eigenvalues (1/L^2 for LBO); only eigenvalues are cached.

        The LBO entry does not depend on alpha (it is cached once, with alpha recorded as 0).
        """
        _check_bc(bc)
        b = self.bundle(0.0 if metric == "lbo" else alpha)
        mass = b.metric_mass(metric)
        pinned = b.pinned(bc)

        def compute():
            return {"evals": generalized_eigs(b.W, mass, n_pairs, pinned=pinned)[0]}

        def valid(a):
            return a.get("evals", np.zeros(0)).shape == (n_pairs,) and np.isfinite(a["evals"]).all()

        params = {"k": n_pairs, "metric": metric, "bc": bc, "alpha": b.alpha, "eps": self.eps}
        if self.cache is None:
            return compute()["evals"]
        return self.cache.get(b.V, b.F, "eigenvalues", params, compute, valid)["evals"]

    def eigenpairs(self, n_pairs: int, metric: str, alpha: float = DEFAULT_ALPHA, bc: str = "neumann"):
        """(evals (n_pairs,), evecs (n, n_pairs)) mass-orthonormal in the metric's own mass (not cached)."""
        b = self.bundle(0.0 if metric == "lbo" else alpha)
        return generalized_eigs(b.W, b.metric_mass(metric), n_pairs, pinned=b.pinned(_check_bc(bc)))

    def dual(self, k: int, alpha: float = DEFAULT_ALPHA, bc: str = "neumann") -> dict:
        """One eigenpair solve per metric at ``alpha``, giving everything the study needs there.

        Returns ``{"lbo_evals", "si_evals"}`` ((k + 1,) with Neumann, (k,) with Dirichlet) and
        ``"sfm"`` (k, k) = ``|C|`` of the first k eigenvectors. Cached (kind ``"dual_descriptor"``);
        the eigenvectors are not stored (a full-resolution TOSCA shape's would take ~9 MB).
        """
        k = _check_k(k)
        n_pairs = n_solved(k, _check_bc(bc))

        def compute():
            lbo_evals, phi = self.eigenpairs(n_pairs, "lbo", alpha, bc)
            si_evals, psi = self.eigenpairs(n_pairs, "si", alpha, bc)
            sfm = np.abs(phi[:, :k].T @ (self._base.mass[:, None] * psi[:, :k]))
            return {"lbo_evals": lbo_evals, "si_evals": si_evals, "sfm": sfm}

        def valid(a):
            return (a.get("lbo_evals", np.zeros(0)).shape == (n_pairs,) and a.get("si_evals", np.zeros(0)).shape
                    == (n_pairs,) and a.get("sfm", np.zeros(0)).shape == (k, k)
                    and all(np.isfinite(a[n]).all() for n in ("lbo_evals", "si_evals", "sfm")))

        params = {"k": k, "bc": bc, "alpha": float(alpha), "eps": self.eps}
        if self.cache is None:
            return compute()
        return self.cache.get(self.mesh.V, self.mesh.F, "dual_descriptor", params, compute, valid)

    def descriptor(self, k: int, metric: str, alpha: float = DEFAULT_ALPHA, bc: str = "neumann"):
        """(k,) normalised spectrum of one metric; see :func:`normalised_spectrum`."""
        return normalised_spectrum(self.eigenvalues(n_solved(_check_k(k), bc), metric, alpha, bc), bc)

    def self_functional_map(self, k: int, alpha: float = DEFAULT_ALPHA, bc: str = "neumann"):
        """(k, k) ``|C|``, ``C_ij = <phi_i, phi~_j>_g = phi_i^T diag(mass) phi~_j``; see :meth:`dual`."""
        return self.dual(k, alpha, bc)["sfm"]


def _mesh_of(mesh) -> Mesh:
    if isinstance(mesh, Mesh):
        return mesh
    if isinstance(mesh, (tuple, list)) and len(mesh) == 2:
        return Mesh.from_arrays(*mesh, quiet=True)
    raise TypeError(f"expected a Mesh or a (V, F) pair, got {type(mesh).__name__}")


def spectra(mesh, k: int = DEFAULT_K, alpha: float = DEFAULT_ALPHA, eps: float = DEFAULT_EPS,
            bc: str = "neumann", cache=None):
    """Raw (unnormalised) LBO and SI-LBO eigenvalues: ``(evals_lbo (k,), evals_si (k,))``, ascending."""
    shape = SpectralShape(_mesh_of(mesh), eps, cache)
    k = _check_k(k)
    return shape.eigenvalues(k, "lbo", alpha, bc), shape.eigenvalues(k, "si", alpha, bc)


def dual_spectrum(mesh, k: int = DEFAULT_K, alpha: float = DEFAULT_ALPHA, eps: float = DEFAULT_EPS,
                  bc: str = "neumann", cache=None) -> np.ndarray:
    """(2k,) normalised LBO spectrum followed by normalised SI-LBO spectrum (paper §4.1)."""
    shape = SpectralShape(_mesh_of(mesh), eps, cache)
    return np.concatenate([shape.descriptor(k, "lbo", alpha, bc), shape.descriptor(k, "si", alpha, bc)])


def self_functional_map(mesh, k: int = DEFAULT_K, alpha: float = DEFAULT_ALPHA, eps: float = DEFAULT_EPS,
                        bc: str = "neumann", cache=None) -> np.ndarray:
    """(k, k) ``|C|`` between the first k LBO and SI-LBO eigenvectors (paper §4.2).

    ``C = Phi^T diag(mass) Phi~`` with ``Phi`` mass-orthonormal and ``Phi~`` SI-mass-orthonormal.
    Absolute values remove the sign ambiguity of eigenvectors; at alpha = 0 the map is the identity
    for a shape with a simple spectrum. With Neumann the constant pair (index 0) is included.
    """
    return SpectralShape(_mesh_of(mesh), eps, cache).self_functional_map(k, alpha, bc)


def combine(lbo: np.ndarray, si: np.ndarray) -> np.ndarray:
    """Dual descriptors from single-metric ones: (N, k) and (N, k) -> (N, 2k)."""
    return np.concatenate([np.atleast_2d(lbo), np.atleast_2d(si)], axis=1)


def compute_collection(shapes, k: int = DEFAULT_K, alphas=(DEFAULT_ALPHA,), alpha: float = DEFAULT_ALPHA,
                       eps: float = DEFAULT_EPS, bc: str = "neumann", n_vertices: int | None = DEFAULT_N_VERTICES,
                       cache=None, progress: bool = False) -> dict:
    """Descriptors of a labelled collection for every alpha of a sweep.

    Args:
        shapes: sequence of objects with ``.name``, ``.cls``, ``.mesh`` (e.g. :class:`~mmpartial.data.tosca.Shape`).
        k: eigenvalues per metric; alphas: SI exponents of the sweep; alpha: the exponent of the
        self functional map and of the per-descriptor table.
        n_vertices: decimation target (None: full resolution).

    Returns:
        dict with ``names``, ``labels`` (N,), ``n_vertices`` (N,) used, ``lbo`` (N, k),
        ``si`` {alpha: (N, k)}, ``sfm`` (N, k, k) at ``alpha``, and ``seconds`` per stage.
    """
    k = _check_k(k)
    _check_bc(bc)
    cache = _as_cache(cache)
    alphas = [float(a) for a in alphas]
    all_alphas = sorted(set(alphas) | {0.0, float(alpha)})
    out = {"names": [], "labels": [], "n_vertices": [], "n_vertices_full": [], "lbo": [],
           "si": {a: [] for a in all_alphas}, "sfm": []}
    t_dec = t_ops = t_eig = 0.0
    for j, shape in enumerate(shapes):
        t0 = time.perf_counter()
        mesh = coarse_mesh(shape.mesh, n_vertices, cache)
        t1 = time.perf_counter()
        sshape = SpectralShape(mesh, eps, cache)
        t2 = time.perf_counter()
        main = sshape.dual(k, alpha, bc)
        out["lbo"].append(normalised_spectrum(main["lbo_evals"], bc))
        for a in all_alphas:
            evals = main["si_evals"] if a == float(alpha) else sshape.eigenvalues(n_solved(k, bc), "si", a, bc)
            out["si"][a].append(normalised_spectrum(evals, bc))
        out["sfm"].append(main["sfm"])
        t3 = time.perf_counter()
        t_dec, t_ops, t_eig = t_dec + t1 - t0, t_ops + t2 - t1, t_eig + t3 - t2
        out["names"].append(shape.name)
        out["labels"].append(shape.cls)
        out["n_vertices"].append(mesh.n_vertices)
        out["n_vertices_full"].append(shape.mesh.n_vertices)
        if progress:
            log.info("[%d/%d] %s: %d -> %d vertices, %.2f s", j + 1, len(shapes), shape.name, shape.mesh.n_vertices,
                     mesh.n_vertices, t3 - t0)
    out["labels"] = np.asarray(out["labels"])
    out["lbo"] = np.asarray(out["lbo"])
    out["si"] = {a: np.asarray(v) for a, v in out["si"].items()}
    out["sfm"] = np.asarray(out["sfm"])
    out["seconds"] = {"decimate": t_dec, "operators": t_ops, "eigen": t_eig}
    return out
