"""Time of the rigid view step (mmpartial.views) beside the network's path, in one run.

    python bench/views.py [--shapes 4] [--repeats 3]

On the first ``--shapes`` SHREC'16 CUTS pairs (``../shared/data/shrec16``; 10 000-vertex full shapes, the
step fits copies decimated to 4000 / 8000 vertices): the whole view step of the pipeline (single-view
share, the fit, the region; ``pipeline._view_step``), the default network path on the same pair
(shipped model, expected-IoU mask ∪ ZoomOut, ``views: off``) and, for the depth buffer the step calls
about 260 times a pair, one ``scan_faces`` call against its implementation before session 11 (pixels
grouped by ``np.unique`` over index rows; the same faces). Medians; writes ``bench/results/views.json``.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def scan_faces_rows(V, F, settings, areas, direction):
    """The depth buffer as before session 11 (pixel ids by np.unique over (u, v) rows)."""
    from mmpartial.data import partiality as P

    centroid = (V[F].mean(axis=1) * areas[:, None]).sum(0) / areas.sum()
    radius = np.linalg.norm(V - centroid, axis=1).max()
    z = np.asarray(direction, float) / np.linalg.norm(direction)
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    distance = settings.scan_distance * radius
    eye = centroid - distance * z
    edge = float(P.face_edge_lengths(V, F).mean())
    Q = np.einsum("sk,mkd->msd", P._SCAN_BARY, V[F]) - eye
    depth = Q @ z
    pix = 0.7 * edge / distance
    iu = np.floor((Q @ x) / depth / pix).astype(np.int64)
    iv = np.floor((Q @ y) / depth / pix).astype(np.int64)
    _, inv = np.unique(np.stack([iu.ravel(), iv.ravel()], 1), axis=0, return_inverse=True)
    inv = inv.ravel()
    buf = np.full(inv.max() + 1, np.inf)
    np.minimum.at(buf, inv, depth.ravel())
    N = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    N /= np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)
    ray = Q[:, 0] / np.linalg.norm(Q[:, 0], axis=1, keepdims=True)
    cos = -np.einsum("ij,ij->i", N, ray)
    tol = 0.5 * edge + 0.7 * edge / np.maximum(cos, settings.scan_grazing)
    seen = (depth.ravel() <= buf[inv] + np.repeat(tol, P._SCAN_BARY.shape[0])).reshape(depth.shape)
    return (cos >= settings.scan_grazing) & (seen.sum(axis=1) >= 4)


def timed(fn, repeats):
    ts, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--shapes", type=int, default=4)
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args(argv)
    from mmpartial.data.partiality import PartialitySettings, scan_faces
    from mmpartial.data.shrec16 import list_cuts, load_sample
    from mmpartial.inference import SHIPPED_DIR, make_initializer
    from mmpartial.mesh import face_areas
    from mmpartial.pipeline import PipelineConfig, _view_step, localize_pair, normalize_pair

    root = REPO.parent / "shared" / "data" / "shrec16"
    net = make_initializer(SHIPPED_DIR / "default.ckpt")
    rows = []
    for name in list_cuts(root)[: a.shapes]:
        s = load_sample(root, name)
        p_n, f_n, _ = normalize_pair(s.partial, s.full)
        step, _ = timed(lambda: _view_step(p_n, f_n, PipelineConfig(second_opinion="off"), {}), a.repeats)
        network, _ = timed(lambda: localize_pair(s.partial, s.full, PipelineConfig(second_opinion="off", views="off"), initializer=net),
                           a.repeats)
        areas = face_areas(f_n.V, f_n.F)
        d = np.array([0.3, -0.5, 0.81])
        new, m1 = timed(lambda: scan_faces(f_n.V, f_n.F, None, PartialitySettings(), areas, direction=d), 5)
        old, m0 = timed(lambda: scan_faces_rows(f_n.V, f_n.F, PartialitySettings(), areas, d), 5)
        rows.append({"shape": name, "n_partial": s.partial.n_vertices, "n_full": s.full.n_vertices,
                     "view_step_s": step, "network_path_s": network, "scan_faces_s": new,
                     "scan_faces_rows_s": old, "same_faces": bool(np.array_equal(m0, m1))})
        print(json.dumps(rows[-1]), flush=True)
    med = {k: float(np.median([r[k] for r in rows])) for k in ("view_step_s", "network_path_s", "scan_faces_s",
                                                                 "scan_faces_rows_s")}
    out = {"command": f"python bench/views.py --shapes {a.shapes} --repeats {a.repeats}",
           "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count(), "loadavg": os.getloadavg()},
           "shapes": rows, "median": med,
           "ratio_view_step_over_network_path": med["view_step_s"] / med["network_path_s"],
           "ratio_scan_faces_rows_over_new": med["scan_faces_rows_s"] / med["scan_faces_s"]}
    (REPO / "bench" / "results" / "views.json").write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out["median"]), out["ratio_view_step_over_network_path"], out["ratio_scan_faces_rows_over_new"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
