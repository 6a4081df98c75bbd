"""PNG pictures of meshes with per-vertex masks (matplotlib, offscreen).

matplotlib's ``Poly3DCollection`` has no depth buffer; faces are drawn back to front by their
centroid depth (painter's algorithm), which is adequate for previews of closed and partial shapes.
"""
from __future__ import annotations

import numpy as np

MASK_COLORS = {False: (0.78, 0.78, 0.80), True: (0.85, 0.25, 0.20)}


def _view_matrix(elev: float, azim: float) -> np.ndarray:
    e, a = np.deg2rad(elev), np.deg2rad(azim)
    Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, np.cos(e), -np.sin(e)], [0, np.sin(e), np.cos(e)]])
    return Rx @ Rz


def draw_mesh(ax, V, F, face_colors, elev=10.0, azim=70.0, up="z"):
    """Draw a shaded mesh into a 2D matplotlib axis (orthographic, Lambert-shaded)."""
    from matplotlib.collections import PolyCollection

    V = np.asarray(V, dtype=np.float64)
    if up == "y":
        V = V[:, [0, 2, 1]] * np.array([1, -1, 1])
    P = (V - V.mean(axis=0)) @ _view_matrix(elev, azim).T  # x right, y depth, z up
    tri = P[F]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True) + 1e-30
    shade = 0.35 + 0.65 * np.abs(normals @ np.array([0.3, -0.8, 0.5]) / np.linalg.norm([0.3, -0.8, 0.5]))
    order = np.argsort(-tri[:, :, 1].mean(axis=1))  # far to near
    colors = np.clip(np.asarray(face_colors)[order, :3] * shade[order, None], 0, 1)
    # edges in the face colour close the anti-aliasing seams through which far faces would show
    ax.add_collection(PolyCollection(tri[order][:, :, [0, 2]], facecolors=colors, edgecolors=colors, linewidths=0.25))
    lo, hi = P[:, [0, 2]].min(axis=0), P[:, [0, 2]].max(axis=0)
    pad = 0.05 * (hi - lo).max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.axis("off")


def mask_face_colors(F, mask, color_on=MASK_COLORS[True], color_off=MASK_COLORS[False]):
    """(m, 3) face colours: a face is coloured 'on' when the majority of its vertices are in ``mask``."""
    frac = np.asarray(mask, dtype=np.float64)[F].mean(axis=1)
    return np.where((frac > 0.5)[:, None], np.array(color_on), np.array(color_off))


def render_masks(path, panels, ncols=None, elev=10.0, azim=70.0, up="z", size=3.2, title=None):
    """Write a PNG grid of meshes with masks.

    Args:
        path: output PNG path.
        panels: list of ``(V, F, mask_or_None, caption)``; mask (n,) bool colours the region red.
        ncols: panels per row (default: all in one row).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ncols = ncols or len(panels)
    nrows = int(np.ceil(len(panels) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(size * ncols, size * nrows), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, (V, F, mask, caption) in zip(axes.ravel(), panels):
        F = np.asarray(F)
        colors = mask_face_colors(F, mask) if mask is not None else np.tile(MASK_COLORS[False], (len(F), 1))
        draw_mesh(ax, V, F, colors, elev=elev, azim=azim, up=up)
        ax.set_title(caption, fontsize=9)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
