"""Corrupted ground truth: the initial masks of the refinement experiments (one definition).

A corruption takes the ground-truth region ``gt`` (n_full,) bool on the full shape (``V`` (n, 3)
in mesh units, ``F`` (m, 3), ``mass`` (n,) lumped vertex areas) and returns a wrong region (n,)
bool:

* ``dilate``: ``rings`` vertex rings added around the region;
* ``erode``: ``rings`` vertex rings removed (never down to nothing: the last non-empty ring stays);
* ``blob``: a connected ``fraction`` of the region's area removed and a connected blob of the same
  area added outside it (the paper-style "20 % replaced by a random wrong blob"). Both pieces are
  geodesic-like balls (edge-length Dijkstra, :func:`mmpartial.graph.grow_ball`) around a vertex
  drawn by mass, the first inside the region, the second outside it (paths stay on their side).

Used by ``mmpartial.evaluation`` (``--init gt-corrupt``) and ``experiments/refinement.py``.
"""
from __future__ import annotations

import numpy as np

from ..graph import adjacency, dilate, erode, grow_ball, random_vertex

KINDS = ("dilate", "erode", "blob")


def corrupt_gt(gt: np.ndarray, V, F, mass, kind: str = "dilate", rings: int = 3, fraction: float = 0.2,
               seed: int = 0) -> np.ndarray:
    """A corrupted ground truth (n,) bool: ``dilate`` / ``erode`` by ``rings`` vertex rings, or
    ``blob`` (any other ``kind``): ``fraction`` of the region's area moved to a random connected
    blob outside it, the random draws seeded by ``seed`` (see the module docstring)."""
    gt = np.asarray(gt, bool)
    if kind == "dilate":
        return dilate(gt, adjacency(F, gt.size), rings)
    if kind == "erode":
        return erode(gt, adjacency(F, gt.size), rings)
    rng = np.random.default_rng(seed)
    area = fraction * mass[gt].sum()
    m = gt & ~grow_ball(F, mass, area, random_vertex(mass, rng, gt), V=V, allowed=gt)
    if (~gt).any():
        m |= grow_ball(F, mass, area, random_vertex(mass, rng, ~gt), V=V, allowed=~gt)
    return m
