"""How much does scanner-like noise move the partial's LBO and SI-LBO targets? (issues 12 and 13)

    python experiments/si_noise.py        # -> reports/eval/nested/si_noise.json

The scale-invariant metric's conformal factor is a power of the Gaussian curvature, which a mesh's
noise changes far more than it changes lengths or areas. The engine's partials carry noise (0.1 of
the mean edge length along the normals, as in training and in the out-of-distribution test sets),
CUTS partials none, and the dual refinement helps engine cuts and holes but lowers scans and
mixtures. This draws the training-side validation pairs of ``reports/generalisation/validate.py``
twice with the same seeds, without noise and with it (the noise is drawn last: the partial's faces,
vertices and correspondence are the same), and compares the dual refinement's targets (k = 20
Dirichlet eigenvalues per metric of the partial at the working density, ``Refiner.targets``): per
pair the mean over i of ``|lambda_i(noisy) / lambda_i(clean) - 1|``, per metric, for the paper's K
and for K diffused by ``RefineConfig.curvature_smoothing`` in ``SMOOTHING``.

The rule for the smoothing to try in the refinement, written before any of these numbers: the
smallest value whose SI shift on the procedural subjects is at most ``RATIO`` times the LBO shift
(at infinite smoothing K is constant and the SI metric a rescaled LBO, so any ratio is reachable; the
smallest such value keeps most of the curvature's detail).

Denoising the partial instead (``DENOISE``: Taubin smoothing of its vertices, added after the first
run found no curvature smoothing that passed): the shift of the denoised noisy partial's targets from
the clean partial's, and, for the harm a denoiser does where there is no noise, of the smoothed clean
partial's. The rule, written before these numbers: the smallest iteration count whose denoised SI
shift on the procedural subjects is at most ``RATIO`` times the LBO shift of the noisy partial, and
whose SI shift on the smoothed clean partials is at most ``CLEAN_HARM``, is worth a refinement run.
"""
from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

OUT = REPO / "reports" / "eval" / "nested" / "si_noise.json"
LINES = OUT.with_name("si_noise_per_pair.jsonl")
PER_SUBJECT = {"synthetic": 4, "engine": 4}
DENOISE = (5, 10, 20)  # Taubin iterations (trimesh.smoothing.filter_taubin, its defaults otherwise)
SMOOTHING = (0.0, 1.0, 2.0, 4.0, 8.0)
RATIO = 1.5
CLEAN_HARM = 0.03


def working(sample):
    """(partial, the full shape's working shape, c), both shapes in the pair's normalised units
    (scaled by ``c``): what the refinement's targets depend on (the working shape only sets the
    partial's working density)."""
    from mmpartial.align import RefineConfig, work_shape
    from mmpartial.pipeline import normalize_pair

    p_n, f_n, c = normalize_pair(sample.partial, sample.full)
    cfg = RefineConfig()
    return p_n, work_shape(f_n, cfg.n_work, cfg.alpha, cfg.eps), c


def targets(partial, work, smoothing: float) -> dict:
    """{metric: (k,)} the dual refinement's targets of ``partial`` (``Refiner.targets`` with
    ``curvature_smoothing=smoothing``) against the working shape ``work``."""
    from mmpartial.align import RefineConfig, partial_targets

    c = RefineConfig(curvature_smoothing=smoothing)
    t, _, _ = partial_targets(partial, c.metric_counts(), work, c.partial_work, c.alpha, c.eps, c.curvature_smoothing)
    return {m: np.asarray(v) for m, v in t.items()}


def taubin(sample, iterations: int):
    """The sample with its partial smoothed by ``iterations`` Taubin steps (vertices moved, nothing else)."""
    import trimesh
    from trimesh.smoothing import filter_taubin

    tm = trimesh.Trimesh(sample.partial.V.copy(), sample.partial.F.copy(), process=False)
    filter_taubin(tm, iterations=iterations)
    return dataclasses.replace(sample, partial=dataclasses.replace(sample.partial, V=np.asarray(tm.vertices)))


def shift(a: dict, b: dict) -> dict:
    return {m: float(np.mean(np.abs(b[m] / a[m] - 1))) for m in a}


def main() -> int:
    from validate import SETTINGS

    from mmpartial.cache import OperatorCache
    from mmpartial.data.partiality import PartialitySettings
    from mmpartial.data.sources import engine_pairs, load_subjects, synthetic_subjects

    cache = OperatorCache()
    data = REPO.parent / "shared" / "data"
    subjects = {"synthetic": synthetic_subjects(1),
                "engine": load_subjects(data / "tosca" / "tosca_hires_76.tar.xz", None, 6000, cache)}
    rows = []
    for set_name, subj in subjects.items():
        draws = {}
        for noise in (0.0, SETTINGS["noise"]):
            st = PartialitySettings.from_dict({**SETTINGS, "noise": noise})
            draws[noise] = engine_pairs(subj, PER_SUBJECT[set_name], 1000, settings=st, null_share=0.0)
        for clean, noisy in zip(draws[0.0], draws[SETTINGS["noise"]]):
            assert clean.name == noisy.name and clean.partial.n_vertices == noisy.partial.n_vertices
            row = {"set": set_name, "name": clean.name, "kind": clean.meta["kind"]}
            pc, work, c = working(clean)  # the same full shape for both draws: one working shape

            def norm(sample):
                return dataclasses.replace(sample.partial, V=sample.partial.V * c)

            for t in SMOOTHING:
                row[str(t)] = shift(targets(pc, work, t), targets(norm(noisy), work, t))
            t_clean = targets(pc, work, 0.0)
            for it in DENOISE:  # the noisy partial denoised, against the clean one as it is; and the clean one smoothed
                row[f"taubin{it}"] = shift(t_clean, targets(norm(taubin(noisy, it)), work, 0.0))
                row[f"taubin{it}_clean"] = shift(t_clean, targets(norm(taubin(clean, it)), work, 0.0))
            rows.append(row)
            print(json.dumps(row), flush=True)
    LINES.write_text("".join(json.dumps(r) + "\n" for r in rows))
    out = {"command": "python experiments/si_noise.py", "noise": SETTINGS["noise"], "smoothing": list(SMOOTHING),
           "sets": {}}
    for set_name in subjects:
        rs = [r for r in rows if r["set"] == set_name]
        out["sets"][set_name] = {"n": len(rs), "by_smoothing": {
            str(t): {"lbo": float(np.mean([r[str(t)]["lbo"] for r in rs])), "si": float(np.mean([r[str(t)]["si"] for r in rs])),
                     "per_kind": {k: {m: float(np.mean([r[str(t)][m] for r in rs if r["kind"] == k])) for m in ("lbo", "si")}
                                  for k in sorted({r["kind"] for r in rs})}} for t in SMOOTHING}}
    for set_name in subjects:
        rs = [r for r in rows if r["set"] == set_name]
        out["sets"][set_name]["denoise"] = {
            f"taubin{it}{suffix}": {m: float(np.mean([r[f"taubin{it}{suffix}"][m] for r in rs])) for m in ("lbo", "si")}
            for it in DENOISE for suffix in ("", "_clean")}
    syn = out["sets"]["synthetic"]["by_smoothing"]
    ok = [t for t in SMOOTHING if syn[str(t)]["si"] <= RATIO * syn[str(t)]["lbo"]]
    out["rule"] = f"the smallest smoothing whose SI shift on the procedural subjects is at most {RATIO} x the LBO shift"
    out["chosen_smoothing"] = min(ok) if ok else None
    den = out["sets"]["synthetic"]["denoise"]
    ok = [it for it in DENOISE if den[f"taubin{it}"]["si"] <= RATIO * syn["0.0"]["lbo"]
          and den[f"taubin{it}_clean"]["si"] <= CLEAN_HARM]
    out["denoise_rule"] = (f"the fewest Taubin iterations with SI shift <= {RATIO} x the noisy LBO shift on the procedural "
                           f"subjects and SI shift of the smoothed clean partials <= {CLEAN_HARM}")
    out["chosen_denoise"] = min(ok) if ok else None
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
