"""Evaluation scores of a predicted region on the full shape (named apart from Riemannian metrics).

Masks are (n,) arrays on the full shape, boolean or soft: a soft mask (any real dtype) counts
vertex ``i`` as inside when ``mask[i] >= 0.5``. Arrays of the wrong length raise ``ValueError``.

* :func:`iou` -- the *geometric* IoU of the paper: area-weighted by the vertex masses,
  ``mass(pred & gt) / mass(pred | gt)``;
* :func:`precision`, :func:`recall` -- area-weighted ``mass(pred & gt) / mass(pred)`` and
  ``/ mass(gt)``;
* :func:`vertex_iou` -- the same IoU counting vertices;
* :func:`best_of_sym` -- the better IoU against the ground truth and its left-right symmetric
  version (SHREC'16 accepts either), labelled ``iou_best_of_sym``;
* :func:`cumulative_iou` / :func:`plot_cumulative_iou` -- fraction of shapes with IoU >= t;
* :func:`trivial_baselines` -- the all-ones mask and a random connected region of the ground
  truth's area, computed by the same code, for every report.

Conventions for empty sets: IoU of two empty masks is 1; precision of an empty prediction is 0;
recall against an empty ground truth is 1.
"""
from __future__ import annotations

import numpy as np

from .graph import grow_ball, half_edge_graph, random_vertex


def as_mask(mask, n: int | None = None, what: str = "mask") -> np.ndarray:
    """(n,) bool from a bool or soft mask (soft: ``>= 0.5`` is inside).

    Raises:
        ValueError: not one-dimensional, wrong length, or NaN in a soft mask.
    """
    if hasattr(mask, "detach"):  # torch tensor
        mask = mask.detach().cpu().numpy()
    mask = np.asarray(mask)
    if mask.ndim != 1:
        raise ValueError(f"{what} must be one-dimensional (n,), got shape {mask.shape}")
    if n is not None and mask.shape[0] != n:
        raise ValueError(f"{what} has {mask.shape[0]} entries, the full shape has {n} vertices")
    if mask.dtype == bool:
        return mask
    if not np.issubdtype(mask.dtype, np.number):
        raise ValueError(f"{what} must be boolean or numeric, got dtype {mask.dtype}")
    if np.issubdtype(mask.dtype, np.floating) and np.isnan(mask).any():
        raise ValueError(f"{what} has NaN entries (vertex {int(np.flatnonzero(np.isnan(mask))[0])})")
    return mask >= 0.5


def _mass(mass, n: int) -> np.ndarray:
    mass = np.asarray(mass, dtype=np.float64)
    if mass.shape != (n,):
        raise ValueError(f"mass has shape {mass.shape}, expected ({n},) like the masks")
    if (mass < 0).any() or not np.isfinite(mass).all():
        raise ValueError("mass must be finite and non-negative")
    return mass


def _pair(pred, gt, mass=None):
    gt = as_mask(gt, None, "gt")
    pred = as_mask(pred, gt.shape[0], "pred")
    if mass is None:
        return pred, gt, None
    return pred, gt, _mass(mass, gt.shape[0])


def iou(pred, gt, mass) -> float:
    """Area-weighted IoU ``mass(pred & gt) / mass(pred | gt)``; pred, gt (n,), mass (n,) in L^2."""
    pred, gt, mass = _pair(pred, gt, mass)
    union = mass[pred | gt].sum()
    return 1.0 if union == 0 else float(mass[pred & gt].sum() / union)


def precision(pred, gt, mass) -> float:
    """Area-weighted ``mass(pred & gt) / mass(pred)`` (0 for an empty prediction)."""
    pred, gt, mass = _pair(pred, gt, mass)
    p = mass[pred].sum()
    return 0.0 if p == 0 else float(mass[pred & gt].sum() / p)


def recall(pred, gt, mass) -> float:
    """Area-weighted ``mass(pred & gt) / mass(gt)`` (1 for an empty ground truth)."""
    pred, gt, mass = _pair(pred, gt, mass)
    g = mass[gt].sum()
    return 1.0 if g == 0 else float(mass[pred & gt].sum() / g)


def vertex_iou(pred, gt) -> float:
    """IoU counting vertices: ``|pred & gt| / |pred | gt|``."""
    pred, gt, _ = _pair(pred, gt)
    union = np.count_nonzero(pred | gt)
    return 1.0 if union == 0 else float(np.count_nonzero(pred & gt) / union)


def best_of_sym(pred, gt, gt_sym, mass) -> dict:
    """IoU against ``gt`` and against the symmetric ``gt_sym`` (or None) and the better one.

    Returns ``{"iou": ..., "iou_sym": ... or None, "iou_best_of_sym": ..., "best": "gt" | "sym"}``.
    """
    a = iou(pred, gt, mass)
    b = None if gt_sym is None else iou(pred, gt_sym, mass)
    best = "sym" if b is not None and b > a else "gt"
    return {"iou": a, "iou_sym": b, "iou_best_of_sym": a if best == "gt" else b, "best": best}


def full_mass(sample) -> np.ndarray:
    """(n_full,) lumped vertex masses of a sample's full shape (what the scores weigh by)."""
    from .operators import lumped_mass

    return lumped_mass(sample.full.V, sample.full.F)


def score_sample(pred, sample, mass=None) -> dict:
    """All scores of ``pred`` on a :class:`~mmpartial.data.Sample`'s full shape.

    Returns a dict: iou, precision, recall, vertex_iou, iou_sym, iou_best_of_sym, best.
    """
    mass = full_mass(sample) if mass is None else mass
    out = {
        "iou": iou(pred, sample.gt_full, mass),
        "precision": precision(pred, sample.gt_full, mass),
        "recall": recall(pred, sample.gt_full, mass),
        "vertex_iou": vertex_iou(pred, sample.gt_full),
    }
    sym = best_of_sym(pred, sample.gt_full, sample.gt_full_sym, mass)
    out.update({k: sym[k] for k in ("iou_sym", "iou_best_of_sym", "best")})
    return out


def cumulative_iou(ious, thresholds=None):
    """Cumulative IoU curve: ``(thresholds, fraction of shapes with IoU >= t)``.

    Args:
        ious: (k,) IoU per shape.
        thresholds: (t,) increasing values in [0, 1]; default ``linspace(0, 1, 101)``.
    """
    ious = np.asarray(ious, dtype=np.float64).ravel()
    if ious.size == 0:
        raise ValueError("cumulative_iou needs at least one IoU")
    t = np.linspace(0.0, 1.0, 101) if thresholds is None else np.asarray(thresholds, dtype=np.float64)
    frac = (ious[None, :] >= t[:, None] - 1e-12).mean(axis=1)
    return t, frac


def plot_cumulative_iou(path, curves: dict, title: str | None = None, panels: list | None = None) -> None:
    """PNG of cumulative IoU curves; ``curves`` maps a label to its (k,) IoUs.

    ``panels``: lists of labels, one panel each, side by side; the curves in no panel (e.g. the
    baselines) are drawn dashed in every panel. None: everything in one panel.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = panels or [list(curves)]
    shared = [k for k in curves if not any(k in g for g in groups)]
    fig, axes = plt.subplots(1, len(groups), figsize=(4.5 * len(groups), 3.5), squeeze=False)
    for ax, group in zip(axes[0], groups):
        for label in group:
            t, frac = cumulative_iou(curves[label])
            ax.plot(t, frac, label=f"{label} (mean {np.mean(curves[label]):.3f})")
        for label in shared:
            t, frac = cumulative_iou(curves[label])
            ax.plot(t, frac, "--", color="0.5" if "random" in label else "0.2", lw=1,
                    label=f"{label} (mean {np.mean(curves[label]):.3f})")
        ax.set_xlabel("IoU")
        ax.set_ylabel("fraction of shapes with IoU >= x")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def random_connected_region(F, mass, area: float, seed=0, V=None) -> np.ndarray:
    """A connected region of at least ``area`` grown from a random vertex.

    The seed vertex is drawn with probability proportional to its mass; vertices are added in
    order of graph distance from it (edge lengths when ``V`` is given, hop counts otherwise),
    i.e. a geodesic-like ball, until the region's mass reaches ``area``
    (:func:`mmpartial.graph.grow_ball` on :func:`mmpartial.graph.half_edge_graph`). Returns (n,) bool.
    """
    mass = np.asarray(mass, dtype=np.float64)
    start = random_vertex(mass, np.random.default_rng(seed))
    return grow_ball(F, mass, area, start, graph=half_edge_graph(F, mass.size, V))


def trivial_baselines(sample_or_gt, mass=None, F=None, seed=0, V=None, n_draws: int = 10) -> dict:
    """Scores of trivial predictions, for every report.

    Args:
        sample_or_gt: a :class:`~mmpartial.data.Sample`, or the (n,) ground-truth mask (then give
            ``mass`` and ``F``, and optionally ``V`` for geodesic-like balls).
        seed: seeds the random regions (draw i uses ``seed + i``).
        n_draws: how many random regions.

    Returns:
        dict with ``all_ones_iou`` (predict the whole shape), ``random_region_iou`` (mean IoU of
        ``n_draws`` random connected regions of the ground truth's area, see
        :func:`random_connected_region`), ``random_region_ious`` (each draw) and the same keys for
        vertex IoU.
    """
    if hasattr(sample_or_gt, "gt_full"):
        gt = sample_or_gt.gt_full
        mass = full_mass(sample_or_gt) if mass is None else mass
        F = sample_or_gt.full.F if F is None else F
        V = sample_or_gt.full.V if V is None else V
    else:
        gt = sample_or_gt
        if mass is None or F is None:
            raise ValueError("trivial_baselines(gt, ...) needs mass and F")
    gt = as_mask(gt, None, "gt")
    mass = _mass(mass, gt.shape[0])
    ones = np.ones(gt.shape[0], bool)
    area = mass[gt].sum()
    ious, vious = [], []
    for i in range(n_draws):
        r = random_connected_region(F, mass, area, seed=seed + i, V=V)
        ious.append(iou(r, gt, mass))
        vious.append(vertex_iou(r, gt))
    return {
        "all_ones_iou": iou(ones, gt, mass),
        "all_ones_vertex_iou": vertex_iou(ones, gt),
        "random_region_iou": float(np.mean(ious)),
        "random_region_ious": ious,
        "random_region_vertex_iou": float(np.mean(vious)),
        "seed": seed,
        "n_draws": n_draws,
    }
