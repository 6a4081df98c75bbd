"""Is the SI half of the cost what noise breaks? Dual against LBO-only, with and without noise (issue 13).

    python experiments/refine_mode_noise.py run [--shard i/n]     # resumable
    python experiments/refine_mode_noise.py summary              # -> reports/eval/nested/refine_mode_noise.json

``si_noise.py`` found that the engine's noise moves the SI targets 2-5 times as far as the LBO ones.
This asks whether that is what the refinement loses on noisy partials: the same training-side
validation pairs as ``si_noise.py`` (``reports/generalisation/validate.py``'s procedural subjects and
real subjects' TOSCA poses, 4 pairs each, seed 1000, all kinds), drawn without and with the noise,
refined from the shipped model's threshold mask in dual mode (k = 20 + 20) and in LBO-only mode
(2k = 40 LBO eigenvalues: the same budget), beside the network mask and ZoomOut. The reading, written
before any run: the SI half is what noise breaks if LBO-only beats dual by at least 0.02 on the noisy
draws and not on the clean ones. Nothing becomes a default here (the default pipeline does not use
the spectral refinement). Per pair: ``refine_mode_noise_per_pair.jsonl``.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "reports" / "generalisation"))
from experiments.records import done, run_summary_main  # noqa: E402
from experiments.records import shard as shard_of  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "refine_mode_noise_per_pair.jsonl"
SUMMARY = OUT / "refine_mode_noise.json"
PER_SUBJECT = 4
MARGIN = 0.02


def draws(levels=None):
    """(noise level, sample) for each level of ``levels`` (default: none and the engine's), pairs in a
    fixed order; the draws of a level do not depend on which other levels are made."""
    from validate import SETTINGS

    from mmpartial.cache import OperatorCache
    from mmpartial.data.partiality import PartialitySettings
    from mmpartial.data.sources import engine_pairs, load_subjects, synthetic_subjects

    data = REPO.parent / "shared" / "data"
    subjects = [synthetic_subjects(1), load_subjects(data / "tosca" / "tosca_hires_76.tar.xz", None, 6000, OperatorCache())]
    for subj in subjects:
        for noise in (0.0, SETTINGS["noise"]) if levels is None else levels:
            st = PartialitySettings.from_dict({**SETTINGS, "noise": noise})
            for s in engine_pairs(subj, PER_SUBJECT, 1000, settings=st, null_share=0.0):
                yield noise, s


def run(shard: str) -> None:
    from mmpartial.inference import SHIPPED_DIR, make_initializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou, trivial_baselines

    i, n = shard_of(shard)
    finished = done(LINES, "name", "noise", "setting")
    base = dict(mask_rule="threshold", union=False)
    settings = {k: PipelineConfig(second_opinion="off", refine=k, **base) for k in ("off", "zoomout", "dual", "lbo")}
    init = make_initializer(SHIPPED_DIR / "default.ckpt")
    with LINES.open("a") as f:
        for j, (noise, s) in enumerate(draws()):
            if j % n != i or all((s.name, noise, k) in finished for k in settings):
                continue
            mass = lumped_mass(s.full.V, s.full.F)
            b = trivial_baselines(s, mass=mass, n_draws=5)
            for name, cfg in settings.items():
                if (s.name, noise, name) in finished:
                    continue
                t0 = time.perf_counter()
                r = localize_pair(s.partial, s.full, cfg, initializer=init)
                row = {"name": s.name, "kind": s.meta["kind"], "noise": noise, "setting": name,
                       "iou": iou(r.mask, s.gt_full, mass), "seconds": time.perf_counter() - t0,
                       "all_ones_iou": b["all_ones_iou"], "random_region_iou": b["random_region_iou"]}
                print(json.dumps(row), file=f, flush=True)
                print(noise, s.name, name, round(row["iou"], 3), flush=True)


def summary() -> dict:
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "python experiments/refine_mode_noise.py run && python experiments/refine_mode_noise.py summary",
           "model": "mmpartial/models/shipped/default.ckpt", "noise": {}}
    for noise in sorted({r["noise"] for r in rows}):
        by = {}
        for r in rows:
            if r["noise"] == noise:
                by.setdefault(r["setting"], {})[r["name"]] = r
        common = sorted(set.intersection(*(set(v) for v in by.values())))
        kinds = sorted({by["off"][x]["kind"] for x in common})
        out["noise"][str(noise)] = {
            "n": len(common), "iou": {k: float(np.mean([v[x]["iou"] for x in common])) for k, v in by.items()},
            "all_ones_iou": float(np.mean([by["off"][x]["all_ones_iou"] for x in common])),
            "random_region_iou": float(np.mean([by["off"][x]["random_region_iou"] for x in common])),
            "per_kind": {kd: {k: float(np.mean([v[x]["iou"] for x in common if by["off"][x]["kind"] == kd])) for k, v in by.items()}
                         for kd in kinds}}
    clean, noisy = out["noise"]["0.0"]["iou"], out["noise"][str(max(float(k) for k in out["noise"]))]["iou"]
    out["reading"] = f"the SI half is what noise breaks if lbo - dual >= {MARGIN} on the noisy draws and < {MARGIN} on the clean ones"
    out["si_is_what_noise_breaks"] = bool(noisy["lbo"] - noisy["dual"] >= MARGIN and clean["lbo"] - clean["dual"] < MARGIN)
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


def main(argv=None) -> int:
    return run_summary_main(__doc__, run, summary, argv)


if __name__ == "__main__":
    raise SystemExit(main())
