"""Does the true region fit the partial's spectrum, and can a calibration make it fit? (issue 13, item 4)

    python experiments/spectral_calibration.py calibrate     # -> reports/eval/nested/spectral_calibration.json
    python experiments/spectral_calibration.py run [--shard i/n]   # resumable refinements, per pair jsonl
    python experiments/spectral_calibration.py summary
    python experiments/spectral_calibration.py cuts    # the same residuals on CUTS shapes (a diagnostic)

``experiments/region_descent.py`` found that descending the spectral cost *from the true region*
ends at IoU 0.77 (k = 20, 1500 working vertices): the cost's minimum is not at the truth. Two
reasons are systematic, not noise: the Hamiltonian's finite wall lets eigenfunctions leak, so its
eigenvalues lie below the region's Dirichlet eigenvalues, more so for higher ones; and the FEM
discretisation error of an eigenvalue grows with it (relative error ~ lambda h^2). Both act on the
*relative* residual ``r_i = lambda_i(true region) / mu_i - 1`` of eigenvalue i, so both can be
measured where the truth is known and corrected where it is not:

* ``calibrate``: on the calibration half of the nested validation pairs (engine plane cuts of the
  SHREC'16 null shapes, ``configs/train/nested.yaml``; the pairs with index 2 and 3 in their class,
  16 pairs; no CUTS partial), ``r_i`` per metric and index for the true region as a step potential
  (``Refiner.mask_cost``'s ``x = -/+ 8``): mean ``b_i`` (bias) and standard deviation ``s_i``.
* ``run``: the pipeline's dual refinement from the network's mask (nested fold-0 checkpoint,
  threshold mask rule, no union: the CUTS ``learned-dual`` setting) on the *other* half (index 0
  and 1, the 16 pairs of ``experiments/refine_k.py``), with the cost as it is and calibrated:
  targets ``mu_i (1 + b_i)`` and weights ``w_i = 1 / s_i^2`` normalised to mean 1 per metric
  (inverse-variance), each alone and both; plus from the true region itself (how far the descent
  drifts).

The calibration (``spectral_calibration.json``) showed a bias that is nearly the same for every
index (-0.08 to -0.12 in both metrics; standard deviations 0.04-0.11): the true region's Hamiltonian
spectrum is that of a region about 9 % too large, a uniform rescaling (eigenvalues scale as 1 / area),
as the potential's wall starting one vertex ring outside the region while the partial's Dirichlet
condition pins its own boundary ring would give. So one more variant was added before any
refinement was run: ``dual_scale``, targets ``mu_i (1 + b)`` with ``b`` the mean bias over the
indices (one number per metric), unweighted. Decision rule, fixed before any refinement number:
``dual_scale`` (the variant the calibration points to) is adopted only if its mean IoU from the
network's masks beats the plain cost by at least 0.01 on the evaluation half; the per-index variants
are reported beside it.

``cuts`` measures the same residuals on SHREC'16 CUTS shapes of folds 1 and 2 (every fourth, 20
shapes; a diagnostic, nothing is chosen from it), where the partial is a cut of a *deformed* pose
with its own meshing, not a cut of the full mesh itself as in the validation pairs, and the dual
refinement (defaults) started from the true region there.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

OUT = REPO / "reports" / "eval" / "nested"
CAL = OUT / "spectral_calibration.json"
CAL_LINES = OUT / "spectral_calibration_residuals.jsonl"
LINES = OUT / "spectral_calibration_per_pair.jsonl"
CHECKPOINT = REPO / "checkpoints" / "nested_fold0.ckpt"
MIN_GAIN = 0.01


def _index_in_class(name: str) -> int:
    return int(name.split("_cut")[1].split("_")[0])


def pairs(half: str):
    from mmpartial.models.datamodule import nested_validation
    from mmpartial.models.train_settings import load_settings

    cfg = load_settings(REPO / "configs" / "train" / "nested.yaml", [])
    for s in nested_validation(cfg.data, progress=False):
        i = _index_in_class(s.name)
        if (half == "calibration") == (i >= 2):
            yield s


def true_region_residuals(s) -> dict:
    """{metric: (k,) lambda_i(true region step potential) / mu_i - 1} with the default RefineConfig."""
    import torch

    from mmpartial.align import Refiner, x_from_mask

    r = Refiner(s.partial, s.full)
    x = x_from_mask(r.work.mask_to_work(s.gt_full), -8.0, 8.0)
    with torch.no_grad():
        r.module(torch.tensor(x, dtype=r.module.x.dtype))
    return {m: (r.module.last[m].numpy() / r.module.mu(m).numpy() - 1.0).tolist() for m in r.module.metrics}


def calibrate() -> dict:
    rows = []
    for s in pairs("calibration"):
        t0 = time.perf_counter()
        rows.append({"name": s.name, **true_region_residuals(s)})
        print(s.name, f"{time.perf_counter() - t0:.1f} s", flush=True)
    CAL_LINES.write_text("".join(json.dumps(r) + "\n" for r in rows))
    out = {"command": "python experiments/spectral_calibration.py calibrate",
           "made_on": "nested validation pairs with index 2 and 3 in their class (engine plane cuts of the SHREC'16 "
                      "null shapes, configs/train/nested.yaml); no CUTS partial",
           "n": len(rows), "pairs": [r["name"] for r in rows], "metrics": residual_stats(rows)}
    CAL.write_text(json.dumps(out, indent=1) + "\n")
    return out


def residual_stats(rows) -> dict:
    """{metric: bias, std, median per index, and their means} of the residual rows."""
    out = {}
    for m in ("lbo", "si"):
        R = np.array([r[m] for r in rows])
        sd = R.std(0, ddof=1)
        out[m] = {"bias": R.mean(0).tolist(), "std": sd.tolist(), "median": np.median(R, 0).tolist(),
                  "mean_bias": float(R.mean()), "mean_std": float(sd.mean())}
    return out


def cuts() -> dict:
    from mmpartial.data.folds import fold_of
    from mmpartial.data.shrec16 import list_cuts, load_shrec16

    root = REPO.parent / "shared" / "data" / "shrec16"
    names = [n for n in list_cuts(root) if fold_of(n) != 0][::4]
    from mmpartial.align import refine
    from mmpartial.operators import lumped_mass
    from mmpartial.scores import iou

    rows = []
    for s in load_shrec16(root, names):
        mask = refine(s.partial, s.full, s.gt_full).mask
        rows.append({"name": s.name, **true_region_residuals(s),
                     "dual_from_truth_iou": iou(mask, s.gt_full, lumped_mass(s.full.V, s.full.F))})
        print(s.name, round(rows[-1]["dual_from_truth_iou"], 3), flush=True)
    out = {"command": "python experiments/spectral_calibration.py cuts",
           "made_on": "SHREC'16 CUTS shapes of folds 1 and 2, every fourth (a diagnostic; nothing chosen from it)",
           "n": len(rows), "shapes": names, "metrics": residual_stats(rows),
           "dual_from_truth_iou": float(np.mean([r["dual_from_truth_iou"] for r in rows])),
           "per_shape_dual_from_truth_iou": {r["name"]: r["dual_from_truth_iou"] for r in rows}}
    (OUT / "spectral_calibration_cuts.json").write_text(json.dumps(out, indent=1) + "\n")
    return out


@contextlib.contextmanager
def calibrated(bias: bool, weights: bool):
    """The refinement's cost with calibrated targets and / or inverse-variance weights (patched in).

    The patched forward is the spectral and area terms of ``DualSpectralAlignment.forward`` with the
    weights; it has no prior term (every run here uses ``prior_weight`` 0)."""
    import torch

    from mmpartial import align

    cal = json.loads(CAL.read_text())["metrics"]
    saved_init, saved_forward = align.DualSpectralAlignment.__init__, align.DualSpectralAlignment.forward

    def init(self, bundle, targets, *a, **kw):
        if bias == "scalar":
            targets = {m: np.asarray(t) * (1.0 + float(np.mean(cal[m]["bias"]))) for m, t in targets.items()}
        elif bias:
            targets = {m: np.asarray(t) * (1.0 + np.asarray(cal[m]["bias"][: len(t)])) for m, t in targets.items()}
        saved_init(self, bundle, targets, *a, **kw)
        self.cal_w = {}
        for m in self.metrics:
            w = 1.0 / np.asarray(cal[m]["std"][: self.mu(m).numel()]) ** 2 if weights else np.ones(self.mu(m).numel())
            self.cal_w[m] = torch.tensor(w / w.mean(), dtype=self.x.dtype)

    def forward(self, x=None):
        from mmpartial.hamiltonian import HamiltonianSpectrum

        cost = 0.0
        for m in self.metrics:
            lam = HamiltonianSpectrum.apply(self.potential(m, x), self.solvers[m], False)
            mu = self.mu(m)
            self.last[m] = lam.detach()
            cost = cost + torch.sum(self.cal_w[m] * (lam - mu) ** 2 / mu ** 2)
        if self.area_weight > 0:
            x = self.x if x is None else x
            region_area = torch.sum(self.mass * 0.5 * (1.0 - torch.tanh(x)))
            cost = cost + self.area_weight * (region_area / self.area - 1.0) ** 2
        return cost

    align.DualSpectralAlignment.__init__, align.DualSpectralAlignment.forward = init, forward
    try:
        yield
    finally:
        align.DualSpectralAlignment.__init__, align.DualSpectralAlignment.forward = saved_init, saved_forward


SETTINGS = {"dual": (False, False), "dual_scale": ("scalar", False), "dual_bias": (True, False),
            "dual_weights": (False, True), "dual_calibrated": (True, True)}


def run(shard: str) -> None:
    from mmpartial.align import refine
    from mmpartial.inference import TorchInitializer
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou, trivial_baselines

    i, n = (int(x) for x in shard.split("/"))
    done = {(r["name"], r["setting"]) for r in map(json.loads, LINES.open())} if LINES.is_file() else set()
    init = TorchInitializer(CHECKPOINT)
    base = dict(mask_rule="threshold", union=False)
    with LINES.open("a") as f:
        for j, s in enumerate(pairs("evaluation")):
            if j % n != i:
                continue
            mass = lumped_mass(s.full.V, s.full.F)
            b = None
            todo = [("network", None, None)] + [(k, v, "network") for k, v in SETTINGS.items()] \
                + [(k + "_from_truth", v, "truth") for k, v in SETTINGS.items() if k in ("dual", "dual_scale")]
            for name, flags, start in todo:
                if (s.name, name) in done:
                    continue
                b = b or trivial_baselines(s, mass=mass, n_draws=5)
                t0 = time.perf_counter()
                with calibrated(*flags) if flags else contextlib.nullcontext():
                    if start == "truth":
                        mask = refine(s.partial, s.full, s.gt_full).mask
                    else:
                        cfg = PipelineConfig(second_opinion="off", refine="dual" if flags else "off", **base)
                        mask = localize_pair(s.partial, s.full, cfg, initializer=init).mask
                row = {"name": s.name, "setting": name, "iou": iou(mask, s.gt_full, mass),
                       "seconds": time.perf_counter() - t0, "all_ones_iou": b["all_ones_iou"],
                       "random_region_iou": b["random_region_iou"]}
                print(json.dumps(row), file=f, flush=True)
                print(s.name, name, round(row["iou"], 3), round(row["seconds"], 1), flush=True)


def summary() -> dict:
    rows = [json.loads(x) for x in LINES.open()]
    by = {}
    for r in rows:
        by.setdefault(r["setting"], {})[r["name"]] = r
    common = sorted(set.intersection(*(set(v) for v in by.values())))
    out = {"command": "python experiments/spectral_calibration.py run && python experiments/spectral_calibration.py summary",
           "made_on": "nested validation pairs with index 0 and 1 in their class (the calibration used 2 and 3); no CUTS partial",
           "checkpoint": str(CHECKPOINT.relative_to(REPO)), "n": len(common), "settings": {}}
    for name, rs in by.items():
        out["settings"][name] = {"iou": float(np.mean([rs[x]["iou"] for x in common])),
                                 "median_seconds": float(np.median([rs[x]["seconds"] for x in common]))}
    first = by["network"]
    out["all_ones_iou"] = float(np.mean([first[x]["all_ones_iou"] for x in common]))
    out["random_region_iou"] = float(np.mean([first[x]["random_region_iou"] for x in common]))
    st = out["settings"]
    out["rule"] = f"adopt dual_scale only if it beats dual by at least {MIN_GAIN} (from network masks)"
    out["adopted"] = bool(st["dual_scale"]["iou"] >= st["dual"]["iou"] + MIN_GAIN)
    out["pairs"] = common
    (OUT / "spectral_calibration_eval.json").write_text(json.dumps(out, indent=1) + "\n")
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("command", choices=["calibrate", "run", "summary", "cuts"])
    p.add_argument("--shard", default="0/1")
    a = p.parse_args(argv)
    if a.command == "calibrate":
        out = calibrate()
        for m, v in out["metrics"].items():
            print(m, "bias", np.round(v["bias"], 3).tolist(), "\n  std", np.round(v["std"], 3).tolist())
    elif a.command == "cuts":
        print(json.dumps({m: {k: v[k] for k in ("mean_bias", "mean_std")} for m, v in cuts()["metrics"].items()}))
    elif a.command == "run":
        run(a.shard)
    else:
        print(json.dumps(summary(), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
