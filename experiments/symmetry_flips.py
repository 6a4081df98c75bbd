"""Are the out-of-distribution failures symmetric flips? A mirror repair and an axiomatic map, measured.

    python experiments/symmetry_flips.py run [--model loso_cat] [--limit N]    # resumable
    python experiments/symmetry_flips.py summary                               # -> JSON

docs/generalisation.md named intrinsic-symmetry flips as the main failure on unseen subjects and an
orientation-aware score as the next step. This measures it on *training-side validation pairs
only*: the leave-one-subject-out model ``loso_<s>`` (``runs/loso/ckpt``) on the engine validation
pairs (seed 1000) of its seven training subjects and on the procedural subjects
(``reports/generalisation/validate.py``'s sets); no test pair is read. Per pair, at the network's
working resolution:

* **orientation score** of a point map T (partial -> full vertex): over the partial's triangles,
  the area-weighted mean sign of ``<(T(b) - T(a)) x (T(c) - T(a)), n_full>`` (n_full the full
  shape's vertex normals at the image). An orientation-preserving map scores near +1; a map onto
  the mirror image (an intrinsic symmetry reverses orientation) near -1. Needs consistently
  oriented meshes, which the engine keeps.
* **the full shape's self-symmetry** S: an orientation-*reversing* functional map of the full
  shape onto itself (pyFM, WKS descriptors, Ren et al. 2018's orientation term) refined by
  ZoomOut. Its own orientation score and how far it is from an involution are recorded.
* **mirror repair**: T' = ZoomOut(S o T); the region of T' and the network mask mirrored by S
  (probability p o S), against the unrepaired ones; the rule "keep the map of higher orientation
  score" and the oracle (better of the two by IoU, a bound).
* **an axiomatic map** that no training touched: WKS at shared energies (the full shape's
  eigenvalue range) on both shapes, a rectangular functional map with Laplacian, descriptor-
  commutativity and orientation terms (pyFM ``FunctionalMapping.fit``), then ZoomOut; its region.

Every IoU stands beside the all-ones mask and a random connected region of the right area. Per pair:
``reports/generalisation/symmetry_flips_per_pair.jsonl``; means: ``symmetry_flips.json``.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

OUT = REPO / "reports" / "generalisation"
PER_PAIR = OUT / "symmetry_flips_per_pair.jsonl"
SUMMARY = OUT / "symmetry_flips.json"
K_SYM = 15  # self-symmetry map: initial basis size (then ZoomOut to the network's eigenbasis)


def orientation_score(F_p: np.ndarray, V_f: np.ndarray, F_f: np.ndarray, corr: np.ndarray) -> float:
    """Area-weighted mean orientation sign of the point map ``corr`` (n_p,) of a mesh with faces
    ``F_p`` into the mesh (V_f, F_f): +1 orientation-preserving, -1 reversing (see module)."""
    from mmpartial.operators import vertex_normals

    X = V_f[corr]
    n_img = np.cross(X[F_p[:, 1]] - X[F_p[:, 0]], X[F_p[:, 2]] - X[F_p[:, 0]])
    n_ref = vertex_normals(V_f, F_f)[corr[F_p]].sum(axis=1)
    w = np.linalg.norm(n_img, axis=1)
    return float((np.sign(np.einsum("ij,ij->i", n_img, n_ref)) * w).sum() / max(w.sum(), 1e-300))


def self_symmetry(mesh, evals, evecs, mass) -> np.ndarray:
    """(n,) an orientation-reversing self-map of ``mesh`` (its intrinsic mirror symmetry)."""
    from pyFM.functional import FunctionalMapping
    from pyFM.mesh import TriMesh
    from pyFM.spectral import FM_to_p2p

    from mmpartial.fmaps import zoomout

    fm = FunctionalMapping(TriMesh(mesh.V, mesh.F), TriMesh(mesh.V.copy(), mesh.F.copy()))
    fm.preprocess(n_descr=50, descr_type="WKS", subsample_step=5, k_process=2 * K_SYM)
    fm.fit(K=(K_SYM, K_SYM), w_descr=1e-1, w_lap=1e-3, w_dcomm=1, w_orient=1, orient_reversing=True)
    e1, e2 = fm.mesh1.eigenvectors[:, :K_SYM], fm.mesh2.eigenvectors[:, :K_SYM]
    p2p = np.asarray(FM_to_p2p(fm.FM_12, e1, e2, n_jobs=1))
    S, _ = zoomout(p2p, evals, evecs, evals, evecs, mass, K_SYM, evecs.shape[1], 4)
    return S


def wks(evals, evecs, energies, sigma):
    """(n, E) WKS (Aubry et al. 2011) at log-energies ``energies``; zero eigenvalues left out."""
    valid = evals > 1e-6 * max(float(evals[-1]), 1e-300)
    loge = np.log(np.clip(evals, 1e-300, None))
    g = np.exp(-(energies[None, :] - loge[:, None]) ** 2 / (2 * sigma ** 2)) * valid[:, None]
    return (evecs ** 2) @ g / (g.sum(0, keepdims=True) + 1e-300)


def axiomatic_map(cf, cp, t, k0=30, n_energies=60, w_orient=1.0) -> np.ndarray:
    """(n_p,) partial -> full vertex map from WKS + orientation functional map + ZoomOut (see module)."""
    from pyFM.functional import FunctionalMapping
    from pyFM.mesh import TriMesh
    from pyFM.spectral import FM_to_p2p

    from mmpartial.fmaps import partial_k, zoomout

    fm = FunctionalMapping(TriMesh(cf.V, cf.F), TriMesh(cp.V, cp.F))
    fm.preprocess(descr_type=None, k_process=t["evecs_f"].shape[1])
    e1, e2 = fm.mesh1.eigenvalues, fm.mesh2.eigenvalues
    kf = e1.size
    kp = partial_k(kf, e1, e2)
    energies = np.linspace(np.log(e1[1]), np.log(e1[kf - 1]), n_energies)
    sigma = 7 * (energies[1] - energies[0])
    fm.add_descriptors(wks(e1, fm.mesh1.eigenvectors, energies, sigma),
                       wks(e2[:kp], fm.mesh2.eigenvectors[:, :kp], energies, sigma), normalize=False)
    k0p = partial_k(k0, e1, e2)
    fm.fit(K=(k0, k0p), w_descr=1e-1, w_lap=1e-3, w_dcomm=1, w_orient=w_orient)
    corr0 = np.asarray(FM_to_p2p(fm.FM_12, fm.mesh1.eigenvectors[:, :k0], fm.mesh2.eigenvectors[:, :k0p], n_jobs=1))
    ef, Ef, ep, Ep, mp = (t[n].double().numpy() for n in ("evals_f", "evecs_f", "evals_p", "evecs_p", "mass_p"))
    corr, _ = zoomout(corr0, ef, Ef, ep, Ep, mp, 16, Ef.shape[1], 4)
    return corr


def _fine(values_coarse, pair):
    """Coarse full-vertex values interpolated to the original full vertices."""
    return (values_coarse[pair.fine_idx_f] * pair.fine_w_f).sum(axis=1)


def pair_row(x, init, zo, cfg) -> dict:
    from mmpartial.data.groundtruth import region_from_image
    from mmpartial.fmaps import zoomout
    from mmpartial.inference import sigmoid
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import network_mask
    from mmpartial.scores import iou, trivial_baselines

    t0 = time.perf_counter()
    pair = init.prepare(x.partial, x.full)
    feats = init.features(pair.tensors)
    cf, cp, t = pair.coarse_f, pair.coarse_p, pair.tensors
    mass = lumped_mass(x.full.V, x.full.F)
    z = zo.run(x.partial, x.full, pair, feats)
    ef, Ef, ep, Ep, mf, mp = (t[n].double().numpy() for n in
                              ("evals_f", "evecs_f", "evals_p", "evecs_p", "mass_f", "mass_p"))
    S = self_symmetry(cf, ef, Ef, mf)
    T2, _ = zoomout(S[z.corr], ef, Ef, ep, Ep, mp, 16, Ef.shape[1], 4)
    zo2 = region_from_image(x.full, cf.V[T2], cp.F)
    pc = sigmoid(feats[3])
    net, net2 = network_mask(_fine(pc, pair), mass, cfg), network_mask(_fine(pc[S], pair), mass, cfg)
    ax = region_from_image(x.full, cf.V[axiomatic_map(cf, cp, t)], cp.F)
    diam = float(np.linalg.norm(cf.V.max(0) - cf.V.min(0)))
    b = trivial_baselines(x, mass=mass, n_draws=5)
    score = lambda m: iou(np.asarray(m, bool), x.gt_full, mass)  # noqa: E731
    return {"name": x.name, "subject": x.cls, "kind": x.meta["kind"],
            "symmetry_orientation": orientation_score(cf.F, cf.V, cf.F, S),
            "symmetry_involution_error": float(np.linalg.norm(cf.V[S[S]] - cf.V, axis=1).mean() / diam),
            "orientation": orientation_score(cp.F, cf.V, cf.F, z.corr),
            "orientation_mirrored": orientation_score(cp.F, cf.V, cf.F, T2),
            "zoomout": score(z.mask), "zoomout_mirrored": score(zo2),
            "network": score(net), "network_mirrored": score(net2),
            "pipeline": score(net | z.mask), "pipeline_mirrored": score(net2 | zo2),
            "axiomatic_wks": score(ax), "all_ones": b["all_ones_iou"], "random_region": b["random_region_iou"],
            "seconds": time.perf_counter() - t0}


def run(model: str, limit: int | None) -> None:
    from mmpartial.cache import OperatorCache
    from mmpartial.fmaps import ZoomOutRefiner
    from mmpartial.inference import TorchInitializer
    from mmpartial.pipeline import PipelineConfig
    from validate import validation_sets

    cache = OperatorCache()
    sets = validation_sets(REPO.parent / "shared" / "data", cache)
    held = model.removeprefix("loso_")
    samples = sets["synthetic"] + [x for x in sets["engine"] if x.cls != held]
    done = {r["name"] for r in map(json.loads, PER_PAIR.open())} if PER_PAIR.is_file() else set()
    init = TorchInitializer(REPO / "runs" / "loso" / "ckpt" / f"{model}.ckpt", cache=cache)
    zo, cfg = ZoomOutRefiner(initializer=init), PipelineConfig(second_opinion="off")
    with PER_PAIR.open("a") as f:
        for x in samples[:limit]:
            if x.name not in done:
                row = {"model": model, **pair_row(x, init, zo, cfg)}
                print(json.dumps(row), file=f, flush=True)
                print(x.name, {k: round(v, 3) for k, v in row.items() if isinstance(v, float)}, flush=True)


def summarize() -> dict:
    rows = [json.loads(line) for line in PER_PAIR.open()]
    keys = ("zoomout", "zoomout_mirrored", "network", "network_mirrored", "pipeline", "pipeline_mirrored",
            "axiomatic_wks", "all_ones", "random_region")
    mean = {k: float(np.mean([r[k] for r in rows])) for k in keys}
    keep = [r["orientation_mirrored"] > r["orientation"] for r in rows]
    mean["zoomout_orientation_rule"] = float(np.mean([r["zoomout_mirrored"] if m else r["zoomout"]
                                                      for r, m in zip(rows, keep)]))
    mean["pipeline_orientation_rule"] = float(np.mean([r["pipeline_mirrored"] if m else r["pipeline"]
                                                       for r, m in zip(rows, keep)]))
    mean["zoomout_oracle"] = float(np.mean([max(r["zoomout"], r["zoomout_mirrored"]) for r in rows]))
    mean["pipeline_oracle"] = float(np.mean([max(r["pipeline"], r["pipeline_mirrored"]) for r in rows]))
    o = np.array([r["orientation"] for r in rows])
    z = np.array([r["zoomout"] for r in rows])
    out = {"command": "python experiments/symmetry_flips.py run && python experiments/symmetry_flips.py summary",
           "split": "validation (training side): engine pairs seed 1000 of the model's training subjects + "
                    "procedural subjects; no test pair",
           "models": sorted({r["model"] for r in rows}), "n_pairs": len(rows), "mean_iou": mean,
           "mirrored_by_rule": int(sum(keep)),
           "orientation_vs_zoomout_iou_pearson": float(np.corrcoef(o, z)[0, 1]),
           "zoomout_iou_where_orientation_below_minus_0.2": float(z[o < -0.2].mean()) if (o < -0.2).any() else None,
           "n_orientation_below_minus_0.2": int((o < -0.2).sum()),
           "symmetry_orientation_median": float(np.median([r["symmetry_orientation"] for r in rows])),
           "symmetry_involution_error_median": float(np.median([r["symmetry_involution_error"] for r in rows]))}
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("command", choices=["run", "summary"])
    p.add_argument("--model", default="loso_cat")
    p.add_argument("--limit", type=int, default=None)
    a = p.parse_args(argv)
    if a.command == "run":
        run(a.model, a.limit)
    else:
        print(json.dumps(summarize(), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
