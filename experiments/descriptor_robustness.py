"""Which input descriptor survives partiality, re-meshing and a change of pose? (issue 12, item 3)

    python experiments/descriptor_robustness.py        # -> reports/generalisation/descriptor_robustness.json

The network's input features are computed inside its forward pass from each shape's eigenbasis
(``mmpartial.models.overlap.hks`` / ``wks``; k = 96 at the working resolution, both shapes in the
pair's normalised units: the full shape has unit area). A feature that identifies a point across
the partial and the full shape gives the matching layers something to match; one that partiality
changes does not. This measures it without any network: for every coarse partial vertex with a
ground-truth counterpart, its nearest neighbour in descriptor space on the full shape (channels
standardised as in ``NORMALISATIONS``), and the distance between that neighbour and the true
counterpart on the full shape (normalised units; 0.1 is about a hand's size on a human of unit
area). Scores per descriptor: the mean of that distance and the fraction of vertices within 0.1.

Pairs (training-side validation only, ``reports/generalisation/validate.py``'s sets): ``synthetic``
(engine partials of the 6 procedural subjects, seed 1000: no real subject), on which the choice is
made, and ``engine`` (TOSCA poses of the 8 real subjects, seed 1000: not the test draws), reported.
The rule, written before any run: a descriptor replaces the shipped one (HKS, t in [1e-3, 1]) in the
next recipe only if its mean distance on ``synthetic`` is at least 10 % lower (with the "own"
standardisation, see ``NORMALISATIONS``).
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

OUT = REPO / "reports" / "generalisation" / "descriptor_robustness.json"
LINES = REPO / "reports" / "generalisation" / "descriptor_robustness_per_pair.jsonl"
SHIPPED = "hks_1e-3_1"
RADIUS = 0.1
MIN_GAIN = 0.10
# channel standardisation before the nearest-neighbour search: "full" (both shapes by the full shape's
# mean and deviation; the first run) or "own" (each shape by its own). "full" turns the large-t HKS
# channels, nearly constant on each shape (exp(-lambda_1 t) is tiny for t near 1) but offset between the
# shapes by log(area ratio), into large distances: an artefact of the measurement, not of what the
# network sees. "own" removes per-shape offsets; it was added after the first run, before its numbers,
# and the rule is applied to it.
NORMALISATIONS = ("full", "own")
RULE_NORMALISATION = "own"


def descriptors() -> dict:
    """name -> function(evals (k,), evecs (n, k)) -> (n, d) features; the shipped one first."""
    from mmpartial.models.overlap import hks, wks

    def hks_range(lo, hi, n=16):
        t = torch.logspace(math.log10(lo), math.log10(hi), n)
        return lambda ev, phi: hks(ev, phi, t)

    def wks_range(lo, hi, n=16):  # the energies OverlapNet derives from an HKS time range
        e = torch.linspace(math.log(1.0 / hi), math.log(1.0 / lo), n)
        sigma = float(e[1] - e[0]) * 2
        return lambda ev, phi: wks(ev, phi, e, sigma)

    return {SHIPPED: hks_range(1e-3, 1.0), "hks_1e-3_1e-1": hks_range(1e-3, 1e-1),
            "hks_3e-3_3e-2": hks_range(3e-3, 3e-2), "wks_1e-3_1": wks_range(1e-3, 1.0),
            "wks_1e-3_1e-1": wks_range(1e-3, 1e-1)}


def matching_error(dp: np.ndarray, df: np.ndarray, Vf: np.ndarray, corr: np.ndarray, norm: str) -> tuple:
    """(mean distance, fraction within RADIUS) of the descriptor nearest neighbours: ``dp`` (n_p, d) and
    ``df`` (n_f, d) descriptors, ``Vf`` (n_f, 3) full-shape positions (normalised units), ``corr`` (n_p,)
    the true full vertex of each partial vertex (-1: none); channels standardised as ``norm`` says."""
    ok = corr >= 0
    ref = (dp, df) if norm == "own" else (df, df)
    a, b = ((x - r.mean(0)) / (r.std(0) + 1e-9) for x, r in zip((dp, df), ref))
    d2 = (a[ok] ** 2).sum(1)[:, None] + (b ** 2).sum(1)[None, :] - 2 * a[ok] @ b.T
    dist = np.linalg.norm(Vf[d2.argmin(1)] - Vf[corr[ok]], axis=1)
    return float(dist.mean()), float((dist < RADIUS).mean())


def pair_scores(item: dict, fns: dict) -> dict:
    """{descriptor: (mean distance, fraction within RADIUS)} for one PairDataset item."""
    corr = item["corr"].numpy()
    Vf = item["xyz_f"].numpy()
    out = {}
    for name, fn in fns.items():
        with torch.no_grad():
            dp = fn(item["evals_p"], item["evecs_p"]).numpy()
            df = fn(item["evals_f"], item["evecs_f"]).numpy()
        for norm in NORMALISATIONS:
            out[f"{name}/{norm}"] = matching_error(dp, df, Vf, corr, norm)
    return out


def main() -> int:
    from validate import validation_sets

    from mmpartial.models.dataset import PairDataset
    from mmpartial.models.datamodule import operator_cache
    from mmpartial.models.train_settings import load_settings

    cfg = load_settings(REPO / "configs" / "train" / "engine.yaml", [])
    cache = operator_cache(cfg.data)
    settings = cfg.data.working()
    fns = descriptors()
    sets = validation_sets(REPO.parent / "shared" / "data", cache)
    rows = []
    for set_name, samples in sets.items():
        ds = PairDataset(samples, settings, cache)
        for name, item in zip(ds.names, ds.items):
            sc = pair_scores(item, fns)
            rows.append({"set": set_name, "name": name, **{k: {"mean_distance": v[0], "within": v[1]} for k, v in sc.items()}})
            print(set_name, name, {k: round(v[0], 3) for k, v in sc.items() if k.endswith("own")}, flush=True)
    LINES.write_text("".join(json.dumps(r) + "\n" for r in rows))
    summary = {"command": "python experiments/descriptor_robustness.py", "radius": RADIUS, "sets": {}}
    for set_name in sets:
        rs = [r for r in rows if r["set"] == set_name]
        summary["sets"][set_name] = {"n": len(rs), **{k: {m: float(np.mean([r[k][m] for r in rs])) for m in ("mean_distance", "within")}
                                                      for k in rows[0] if "/" in k}}
    syn = summary["sets"]["synthetic"]
    names = [f"{k}/{RULE_NORMALISATION}" for k in fns]
    shipped = f"{SHIPPED}/{RULE_NORMALISATION}"
    best = min(names, key=lambda k: syn[k]["mean_distance"])
    summary["rule"] = (f"a descriptor replaces {SHIPPED} only if its mean distance on the synthetic set is at least "
                       f"{MIN_GAIN:.0%} lower")
    summary["rule_normalisation"] = RULE_NORMALISATION
    summary["chosen"] = best if syn[best]["mean_distance"] <= (1 - MIN_GAIN) * syn[shipped]["mean_distance"] else shipped
    OUT.write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
