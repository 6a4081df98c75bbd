"""Retrieval scores of shape descriptors: distances, nearest-neighbour accuracy, mean average
precision, the separation ratio, cluster agreement and classical MDS (paper §4, docs/descriptors.md).

Every function takes a (N, N) distance matrix and (N,) class labels; a shape is never its own
neighbour.
"""
from __future__ import annotations

import numpy as np

FOCUS_CLASSES = ("cat", "dog", "wolf")  # the classes the SI metric is meant to tell apart (paper §4)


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
