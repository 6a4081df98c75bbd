"""Multi-metric shape descriptors and retrieval scores (paper §3-4).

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
import json
import logging
import os
import platform
import time
from pathlib import Path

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
FOCUS_CLASSES = ("cat", "dog", "wolf")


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


def descriptor_distances(X: np.ndarray) -> np.ndarray:
    """(N, N) Euclidean distances between the rows of ``X`` (N, d); (N, k, k) maps are flattened
    first, giving Frobenius distances."""
    X = np.asarray(X, dtype=np.float64)
    X = X.reshape(X.shape[0], -1)
    sq = np.sum(X * X, axis=1)
    D2 = sq[:, None] + sq[None, :] - 2.0 * X @ X.T
    D = np.sqrt(np.clip(D2, 0.0, None))
    np.fill_diagonal(D, 0.0)
    return 0.5 * (D + D.T)


# ---------------------------------------------------------------------------------------------
# retrieval scores


def _check_dist(D, labels):
    D = np.asarray(D, dtype=np.float64)
    labels = np.asarray(labels)
    if D.ndim != 2 or D.shape[0] != D.shape[1]:
        raise ValueError(f"distance matrix must be square, got {D.shape}")
    if labels.shape != (D.shape[0],):
        raise ValueError(f"labels has shape {labels.shape}, expected ({D.shape[0]},)")
    if D.shape[0] < 2:
        raise ValueError("need at least two shapes")
    return D, labels


def _ranking(D: np.ndarray, i: int) -> np.ndarray:
    """Other shapes ordered by distance to shape i (ties kept in index order)."""
    order = np.argsort(D[i], kind="stable")
    return order[order != i]


def nearest_neighbour_accuracy(D, labels) -> float:
    """Leave-one-out 1-NN accuracy: fraction of shapes whose nearest *other* shape shares its class
    (ties broken by index). Shapes alone in their class count as misses."""
    D, labels = _check_dist(D, labels)
    hits = [labels[_ranking(D, i)[0]] == labels[i] for i in range(D.shape[0])]
    return float(np.mean(hits))


def average_precision(D, labels, i: int) -> float | None:
    """AP of query i: mean over the other shapes of its class of the precision at their rank.
    None when no other shape shares its class."""
    D, labels = _check_dist(D, labels)
    rel = labels[_ranking(D, i)] == labels[i]
    if not rel.any():
        return None
    ranks = np.flatnonzero(rel) + 1
    return float(np.mean(np.arange(1, ranks.size + 1) / ranks))


def mean_average_precision(D, labels) -> float:
    """mAP over all queries that have at least one other shape of their class."""
    aps = [average_precision(D, labels, i) for i in range(np.asarray(D).shape[0])]
    aps = [a for a in aps if a is not None]
    if not aps:
        raise ValueError("no class has two shapes; mAP undefined")
    return float(np.mean(aps))


def separation_ratio(D, labels) -> float:
    """Mean inter-class distance / mean intra-class distance, over unordered pairs (paper §4.1)."""
    D, labels = _check_dist(D, labels)
    iu = np.triu_indices(D.shape[0], 1)
    same = labels[iu[0]] == labels[iu[1]]
    if not same.any() or same.all():
        raise ValueError("separation needs both intra- and inter-class pairs")
    intra = D[iu][same].mean()
    if intra <= 0:
        return float("inf")
    return float(D[iu][~same].mean() / intra)


def cluster_agreement(D, labels) -> dict:
    """Average-linkage clustering of D cut into as many clusters as classes, against the labels.

    Returns ``{"adjusted_rand": ARI, "exact": bool}`` (exact: the clusters are the classes).
    """
    from scipy.cluster.hierarchy import fcluster, linkage
    from scipy.spatial.distance import squareform
    from sklearn.metrics import adjusted_rand_score

    D, labels = _check_dist(D, labels)
    n_cls = np.unique(labels).size
    Z = linkage(squareform(D, checks=False), method="average")
    clusters = fcluster(Z, t=n_cls, criterion="maxclust")
    ari = float(adjusted_rand_score(labels, clusters))
    return {"adjusted_rand": ari, "exact": bool(np.isclose(ari, 1.0))}


def per_query(D, labels, names) -> list[dict]:
    """One record per shape (query): its nearest other shape, whether that shares its class, and its
    average precision (None alone in its class); ``nn_accuracy`` and ``map`` are their means."""
    D, labels = _check_dist(D, labels)
    out = []
    for i in range(D.shape[0]):
        j = int(_ranking(D, i)[0])
        out.append({"name": str(names[i]), "cls": str(labels[i]), "nearest": str(names[j]),
                    "nn_correct": bool(labels[j] == labels[i]), "ap": average_precision(D, labels, i)})
    return out


def retrieval_scores(D, labels) -> dict:
    """``{"nn_accuracy", "map", "separation"}`` of a distance matrix; see the functions above."""
    return {
        "nn_accuracy": nearest_neighbour_accuracy(D, labels),
        "map": mean_average_precision(D, labels),
        "separation": separation_ratio(D, labels),
    }


def subset_scores(D, labels, classes=FOCUS_CLASSES) -> dict | None:
    """Scores restricted to the shapes of ``classes`` (e.g. cat, dog, wolf), with cluster agreement
    and each pair's separation ratio; None if fewer than two of the classes are present."""
    D, labels = _check_dist(D, labels)
    keep = np.isin(labels, classes)
    present = [c for c in classes if c in set(labels[keep].tolist())]
    if len(present) < 2:
        return None
    Ds, ls = D[np.ix_(keep, keep)], labels[keep]
    out = {"classes": present, **retrieval_scores(Ds, ls), **cluster_agreement(Ds, ls), "pairs": {}}
    for a_i, a in enumerate(present):
        for b in present[a_i + 1:]:
            sel = np.isin(ls, [a, b])
            out["pairs"][f"{a}-{b}"] = {
                "separation": separation_ratio(Ds[np.ix_(sel, sel)], ls[sel]),
                "nn_accuracy": nearest_neighbour_accuracy(Ds[np.ix_(sel, sel)], ls[sel]),
            }
    return out


def classical_mds(D, dim: int = 2) -> np.ndarray:
    """(N, dim) classical (Torgerson) MDS embedding of a distance matrix; deterministic up to the
    sign of each axis, which is fixed so that the largest-magnitude coordinate is positive."""
    D = np.asarray(D, dtype=np.float64)
    n = D.shape[0]
    J = np.eye(n) - 1.0 / n
    B = -0.5 * J @ (D * D) @ J
    w, U = np.linalg.eigh(0.5 * (B + B.T))
    order = np.argsort(w)[::-1][:dim]
    X = U[:, order] * np.sqrt(np.clip(w[order], 0.0, None))
    flip = np.sign(X[np.argmax(np.abs(X), axis=0), np.arange(dim)])
    return X * np.where(flip == 0, 1.0, flip)


# ---------------------------------------------------------------------------------------------
# plots


def _class_colors(classes):
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    return {c: cmap(i % 10) for i, c in enumerate(classes)}


def plot_mds(path, embeddings: dict, labels, title: str | None = None) -> None:
    """PNG of 2D embeddings side by side, one panel per ``{caption: (N, 2)}``, coloured by class."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = np.asarray(labels)
    classes = sorted(set(labels.tolist()))
    colors = _class_colors(classes)
    fig, axes = plt.subplots(1, len(embeddings), figsize=(4.2 * len(embeddings), 4.4), squeeze=False)
    for ax, (caption, X) in zip(axes[0], embeddings.items()):
        for c in classes:
            sel = labels == c
            ax.scatter(X[sel, 0], X[sel, 1], s=28, color=colors[c], label=c, edgecolors="k", linewidths=0.3)
        ax.set_title(caption, fontsize=10)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_aspect("equal", adjustable="datalim")
    axes[0][-1].legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=9, frameon=False)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def plot_separation(path, alphas, curves: dict, title: str | None = None,
                    ylabel: str = "separation / separation at alpha = 0", scores: dict | None = None) -> None:
    """PNG of ``{name: (len(alphas),) values}`` against alpha (paper Fig. 5); with ``scores``
    (``{label: values}``, e.g. mAP per alpha) a second panel shows them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ncols = 1 if scores is None else 2
    fig, axes = plt.subplots(1, ncols, figsize=(5.2 * ncols, 3.9), squeeze=False)
    styles = {"lbo": dict(ls="--", color="0.4"), "si": dict(marker="s", color="tab:orange"),
              "both": dict(marker="o", color="tab:blue")}
    ax = axes[0][0]
    for name, values in curves.items():
        ax.plot(alphas, values, label=name, **styles.get(name, dict(marker=".")))
    ax.set_xlabel("alpha")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9)
    if title:
        ax.set_title(title, fontsize=10)
    if scores is not None:
        ax = axes[0][1]
        for label, values in scores.items():
            name = label.split()[-1]
            ls = ":" if label.startswith("nn") else "-"
            st = dict(styles.get(name, {}))
            st["ls"] = "--" if name == "lbo" else ls
            ax.plot(alphas, values, label=label, **st)
        ax.set_xlabel("alpha")
        ax.set_ylabel("retrieval score")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title("mAP (solid) and 1-NN accuracy (dotted)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------
# the retrieval study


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


def _scores_for(D, labels, focus) -> dict:
    s = retrieval_scores(D, labels)
    s.update(cluster_agreement(D, labels))
    sub = subset_scores(D, labels, focus)
    if sub is not None:
        s["focus"] = sub
    return s


def retrieval_study(data: dict, alpha: float = DEFAULT_ALPHA, focus=FOCUS_CLASSES) -> dict:
    """Scores per descriptor at ``alpha`` and per alpha of the sweep, from :func:`compute_collection`.

    ``separation_normalised`` divides a descriptor's separation ratio by its value at alpha = 0
    (where SI-LBO = LBO, so the SI and dual descriptors reduce to the LBO one).
    """
    labels = data["labels"]
    alpha = float(alpha)
    D_lbo = descriptor_distances(data["lbo"])
    base = separation_ratio(D_lbo, labels)  # every descriptor's alpha = 0 value
    per_descriptor = {
        "lbo": _scores_for(D_lbo, labels, focus),
        "si": _scores_for(descriptor_distances(data["si"][alpha]), labels, focus),
        "both": _scores_for(descriptor_distances(combine(data["lbo"], data["si"][alpha])), labels, focus),
        "sfm": _scores_for(descriptor_distances(data["sfm"]), labels, focus),
    }
    for name in ("lbo", "si", "both"):
        per_descriptor[name]["separation_normalised"] = per_descriptor[name]["separation"] / base
    per_alpha = []
    for a in sorted(data["si"]):
        D_si = descriptor_distances(data["si"][a])
        D_both = descriptor_distances(combine(data["lbo"], data["si"][a]))
        row = {"alpha": a, "si": _scores_for(D_si, labels, focus), "both": _scores_for(D_both, labels, focus)}
        for name in ("si", "both"):
            row[name]["separation_normalised"] = row[name]["separation"] / base
        per_alpha.append(row)
    both, lbo, si = (per_descriptor[n]["separation"] for n in ("both", "lbo", "si"))
    claims = {
        "both_separates_better_than_lbo": bool(both > lbo),
        "both_separates_better_than_si": bool(both > si),
    }
    if "focus" in per_descriptor["both"]:
        claims["focus_classes_separate_clusters_both"] = per_descriptor["both"]["focus"]["exact"]
        claims["focus_nn_accuracy_both"] = per_descriptor["both"]["focus"]["nn_accuracy"]
    return {"alpha": alpha, "per_descriptor": per_descriptor, "per_alpha": per_alpha, "claims": claims}


def parse_alphas(text: str) -> list[float]:
    """``"0,0.1,...,1"`` (or with the ellipsis character) -> [0.0, 0.1, ..., 1.0]; plain lists too."""
    parts = [p.strip() for p in text.replace("\u2026", "...").split(",") if p.strip()]
    if "..." in parts:
        i = parts.index("...")
        if i < 2 or i != len(parts) - 2:
            raise ValueError(f"--alphas {text!r}: write 'a,b,...,c' (two values, '...', the last)")
        a, b, c = float(parts[i - 2]), float(parts[i - 1]), float(parts[i + 1])
        step = b - a
        if step <= 0:
            raise ValueError(f"--alphas {text!r}: the step must be positive")
        n = int(round((c - a) / step))
        if not np.isclose(a + n * step, c):
            raise ValueError(f"--alphas {text!r}: {c} is not on the grid {a} + i * {step}")
        values = [float(p) for p in parts[: i - 2]] + [round(a + j * step, 10) for j in range(n + 1)]
    else:
        values = [float(p) for p in parts]
    for v in values:
        if not 0.0 <= v <= 1.0:
            raise ValueError(f"--alphas: {v} is outside [0, 1]")
    if not values:
        raise ValueError("--alphas: no values")
    return sorted(set(values))


def _read_labels(spec: str) -> dict | None:
    if spec == "from-filename":
        return None
    path = Path(spec)
    if not path.is_file():
        raise ValueError(f"--labels {spec!r}: neither 'from-filename' nor a file")
    if path.suffix.lower() == ".json":
        return {str(k): str(v) for k, v in json.loads(path.read_text()).items()}
    labels = {}
    for line_no, line in enumerate(path.read_text().splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = [p.strip() for p in line.replace("\t", ",").split(",")]
        if len(parts) != 2:
            raise ValueError(f"{path}:{line_no}: expected 'name,class', got {line!r}")
        labels[parts[0]] = parts[1]
    return labels


def machine_info() -> dict:
    return {"platform": platform.platform(), "python": platform.python_version(),
            "cpu_count": os.cpu_count(), "processor": platform.processor() or platform.machine()}


def run_retrieval(shapes_source, out_dir, k=DEFAULT_K, alphas=None, alpha=DEFAULT_ALPHA, eps=DEFAULT_EPS,
                  bc="neumann", n_vertices=DEFAULT_N_VERTICES, labels="from-filename", cache=None,
                  command=None, progress=False, save_descriptors=False) -> dict:
    """Read a labelled collection, compute descriptors, write ``summary.json`` and the PNGs to ``out_dir``.

    With ``save_descriptors`` also ``descriptors.npz`` (names, labels, lbo (N, k), alphas, si (A, N, k),
    sfm (N, k, k)). Returns the summary dict.
    """
    from .data.tosca import default_extract_dir, is_archive, load_shapes

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    alphas = list(alphas) if alphas is not None else [0.0, alpha, 1.0]
    t0 = time.perf_counter()
    extract_dir = None
    if cache is not None and Path(shapes_source).is_file() and is_archive(shapes_source):
        root = cache.root if isinstance(cache, OperatorCache) else Path(cache)
        extract_dir = root / "shapes" / default_extract_dir(shapes_source).name
    shapes = load_shapes(shapes_source, labels=_read_labels(labels), extract_dir=extract_dir)
    t_read = time.perf_counter() - t0
    data = compute_collection(shapes, k=k, alphas=alphas, alpha=alpha, eps=eps, bc=bc,
                              n_vertices=n_vertices, cache=cache, progress=progress)
    t_desc = time.perf_counter() - t0 - t_read
    study = retrieval_study(data, alpha=alpha)
    lab = data["labels"]
    classes = {c: int((lab == c).sum()) for c in sorted(set(lab.tolist()))}
    note = f"{len(shapes)} shapes, {len(classes)} classes"
    if "tosca" in str(shapes_source).lower() and "gorilla" not in classes:
        note += "; TOSCA without its 4 gorilla shapes (no full-resolution copy), so 8 classes, not 9"

    embeddings = {
        "LBO only": classical_mds(descriptor_distances(data["lbo"])),
        f"SI-LBO only (alpha={alpha:g})": classical_mds(descriptor_distances(data["si"][float(alpha)])),
        f"both (alpha={alpha:g})": classical_mds(descriptor_distances(combine(data["lbo"], data["si"][float(alpha)]))),
    }
    plot_mds(out_dir / "mds.png", embeddings, lab, title=f"classical MDS of descriptor distances, k={k}\n{note}")
    sweep = [r["alpha"] for r in study["per_alpha"]]
    plot_separation(
        out_dir / "separation_vs_alpha.png", sweep,
        {"both": [r["both"]["separation_normalised"] for r in study["per_alpha"]],
         "si": [r["si"]["separation_normalised"] for r in study["per_alpha"]],
         "lbo": [1.0] * len(sweep)},
        title=f"class separation vs alpha, k={k} ({len(classes)} classes)",
        scores={"mAP both": [r["both"]["map"] for r in study["per_alpha"]],
                "mAP si": [r["si"]["map"] for r in study["per_alpha"]],
                "mAP lbo": [study["per_descriptor"]["lbo"]["map"]] * len(sweep),
                "nn both": [r["both"]["nn_accuracy"] for r in study["per_alpha"]],
                "nn si": [r["si"]["nn_accuracy"] for r in study["per_alpha"]],
                "nn lbo": [study["per_descriptor"]["lbo"]["nn_accuracy"]] * len(sweep)},
    )
    summary = {
        "command": command,
        "source": str(shapes_source),
        "note": note,
        "classes": classes,
        "shapes": [{"name": n, "cls": c, "n_vertices_full": int(nf), "n_vertices_used": int(nu)}
                   for n, c, nf, nu in zip(data["names"], lab.tolist(), data["n_vertices_full"], data["n_vertices"])],
        "params": {"k": k, "bc": bc, "drop_zero_eigenvalue": bc == "neumann", "normalisation": "L2 per metric",
                   "distance": "euclidean (sfm: frobenius of |C|)", "eps": eps, "alpha": alpha,
                   "alphas": sorted(data["si"]), "decimation_target_vertices": n_vertices,
                   "focus_classes": list(FOCUS_CLASSES)},
        **study,
        "seconds": {"read": t_read, "descriptors": t_desc, **data["seconds"]},
        "machine": machine_info(),
    }
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    # per-shape records of the per-descriptor table (its nn_accuracy and map are their means)
    dists = {"lbo": descriptor_distances(data["lbo"]), "si": descriptor_distances(data["si"][float(alpha)]),
             "both": descriptor_distances(combine(data["lbo"], data["si"][float(alpha)])),
             "sfm": descriptor_distances(data["sfm"])}
    lines = [json.dumps({"descriptor": name, "alpha": float(alpha), **r})
             for name, D in dists.items() for r in per_query(D, lab, data["names"])]
    (out_dir / "per_shape.jsonl").write_text("\n".join(lines) + "\n")
    if save_descriptors:
        np.savez_compressed(
            out_dir / "descriptors.npz", names=np.asarray(data["names"]), labels=lab, lbo=data["lbo"],
            alphas=np.asarray(sorted(data["si"])), si=np.stack([data["si"][a] for a in sorted(data["si"])]),
            sfm=data["sfm"], sfm_alpha=np.float64(alpha),
        )
    return summary
