"""Does the scale-invariant metric give the network a better input? (issue 12 item 3; the project's second metric)

    python experiments/descriptor_si.py     # -> reports/generalisation/descriptor_si.json (+ _per_pair.jsonl)

The network's input is the heat kernel signature of the regular metric's LBO (``hks_1e-3_1``, 16 times in
[1e-3, 1]). The scale-invariant metric ``g~ = (sqrt(eps + K^2))^alpha g`` (alpha 0.33, eps 1e-8) weights the
metric by curvature, so its spectrum sees curved details (fingertips, tails, ears) that the regular one
averages away, and local proportions, which differ between subjects, matter to it less. This measures the
SI-LBO's heat kernel signature as an input exactly as ``descriptor_robustness.py`` (session 9) measured the
others, without any network: at the network's working resolution (``configs/train/engine.yaml``: the same
decimations and eigenbasis size k), each coarse partial vertex's nearest neighbour in descriptor space on
the full shape (each shape's channels standardised on their own), and that neighbour's distance from the
true counterpart (normalised units: the full shape of unit area). The SI eigenpairs are those of
:class:`mmpartial.descriptors.SpectralShape` on the coarse meshes (the prescaled units the network sees),
their eigenvalues multiplied by the full shape's SI area so that heat times are relative as for the LBO.

Descriptors: ``hks_1e-3_1`` (shipped), ``si_hks_1e-3_1`` (the SI-LBO's, same times), ``hks+si_hks`` (both,
32 channels) and ``hks+si_hks_1e-3_1e-1`` (the SI half over the shorter times, where details live).

Pairs (training side only): ``validate.py``'s ``synthetic`` (engine partials of 6 procedural subjects, seed
1000: no real subject) and ``engine`` (the 8 real subjects' TOSCA poses, seed 1000; not the test draws).
Rule, written before any run (session 9's bar): a candidate earns a network recipe only if its mean distance
on ``synthetic`` is at least 10 % lower than the shipped HKS's **and** not higher on ``engine``; the best such
candidate is named in the JSON (``chosen``), else the shipped one.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

from experiments.descriptor_robustness import MIN_GAIN, RADIUS, matching_error  # noqa: E402

OUT = REPO / "reports" / "generalisation" / "descriptor_si.json"
LINES = REPO / "reports" / "generalisation" / "descriptor_si_per_pair.jsonl"
SHIPPED = "hks_1e-3_1"


def times(lo: float, hi: float, n: int = 16) -> torch.Tensor:
    return torch.logspace(math.log10(lo), math.log10(hi), n)


def si_basis(mesh, k: int, area: float | None = None):
    """(evals (k,) times ``area`` (the full shape's SI area; this mesh's own when None), evecs (n, k),
    SI area) of the SI-LBO of ``mesh`` (Neumann, the default alpha and eps)."""
    from mmpartial.descriptors import SpectralShape
    from mmpartial.operators import DEFAULT_ALPHA

    shape = SpectralShape(mesh)
    evals, evecs = shape.eigenpairs(k, "si", DEFAULT_ALPHA)
    a = float(shape.bundle(DEFAULT_ALPHA).mass_si.sum()) if area is None else area
    return np.clip(evals, 0, None) * a, evecs, a


def descriptors(item: dict, si_p, si_f) -> dict:
    """name -> (partial (n_p, d), full (n_f, d)) descriptors of one pair."""
    from mmpartial.models.overlap import hks

    def h(ev, phi, t):
        return hks(torch.as_tensor(ev, dtype=torch.float64), torch.as_tensor(phi, dtype=torch.float64),
                   t.double()).numpy()

    lbo = {w: h(item[f"evals_{w}"], item[f"evecs_{w}"], times(1e-3, 1.0)) for w in ("p", "f")}
    si = {w: h(b[0], b[1], times(1e-3, 1.0)) for w, b in (("p", si_p), ("f", si_f))}
    si_short = {w: h(b[0], b[1], times(1e-3, 1e-1)) for w, b in (("p", si_p), ("f", si_f))}
    return {SHIPPED: (lbo["p"], lbo["f"]), "si_hks_1e-3_1": (si["p"], si["f"]),
            "hks+si_hks": tuple(np.hstack([lbo[w], si[w]]) for w in ("p", "f")),
            "hks+si_hks_1e-3_1e-1": tuple(np.hstack([lbo[w], si_short[w]]) for w in ("p", "f"))}


def main() -> int:
    from validate import validation_sets

    from mmpartial.models.datamodule import operator_cache
    from mmpartial.models.dataset import PairDataset, working_pair
    from mmpartial.models.train_settings import load_settings

    cfg = load_settings(REPO / "configs" / "train" / "engine.yaml", [])
    cache = operator_cache(cfg.data)
    settings = cfg.data.working()
    sets = validation_sets(REPO.parent / "shared" / "data", cache)
    rows = []
    for set_name, samples in sets.items():
        ds = PairDataset(samples, settings, cache)
        for s, name, item in zip(samples, ds.names, ds.items):
            w = working_pair(s.partial, s.full, settings, cache)  # the coarse meshes of this very item
            k = int(item["evals_f"].shape[0])
            si_f = si_basis(w.dec_f.coarse, k)
            si_p = si_basis(w.dec_p.coarse, k, area=si_f[2])
            corr, Vf = item["corr"].numpy(), item["xyz_f"].numpy()
            sc = {d: matching_error(dp, df, Vf, corr, "own") for d, (dp, df) in descriptors(item, si_p, si_f).items()}
            rows.append({"set": set_name, "name": name, **{d: {"mean_distance": v[0], "within": v[1]} for d, v in sc.items()}})
            print(set_name, name, {d: round(v[0], 3) for d, v in sc.items()}, flush=True)
    LINES.write_text("".join(json.dumps(r) + "\n" for r in rows))
    names = [d for d in rows[0] if d not in ("set", "name")]
    out = {"command": "python experiments/descriptor_si.py", "radius": RADIUS, "normalisation": "own", "sets": {}}
    for set_name in sets:
        rs = [r for r in rows if r["set"] == set_name]
        out["sets"][set_name] = {"n": len(rs), **{d: {m: float(np.mean([r[d][m] for r in rs])) for m in ("mean_distance", "within")}
                                                  for d in names}}
    syn, eng = out["sets"]["synthetic"], out["sets"]["engine"]
    ok = [d for d in names if d != SHIPPED and syn[d]["mean_distance"] <= (1 - MIN_GAIN) * syn[SHIPPED]["mean_distance"]
          and eng[d]["mean_distance"] <= eng[SHIPPED]["mean_distance"]]
    out["rule"] = (f"a candidate earns a network recipe only if its mean distance on synthetic is at least {MIN_GAIN:.0%} "
                   f"lower than {SHIPPED}'s and not higher on engine")
    out["chosen"] = min(ok, key=lambda d: syn[d]["mean_distance"]) if ok else SHIPPED
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
