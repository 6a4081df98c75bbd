"""Refinement experiments on SHREC'16 CUTS: corrupted ground truth (acceptance 2), axiomatic
multi-start (acceptance 3), mask-rule tuning on training folds, summary and pictures
(``summary`` writes ``reports/refinement/summary.json``, ``pictures`` ``reports/refinement/*.png``).

Every run appends one JSON line to ``<out>/runs.jsonl`` and stores the saturated potential mapped
to full resolution (``u_full``) in ``<out>/u/<tag>.npz``, so the potential -> mask rule can be tuned
afterwards (on training folds only) and applied to test-fold runs without re-optimising.

    python experiments/refinement.py corrupt --fold 0 --out /tmp/refine_runs
    python experiments/refinement.py corrupt --train-of 0 --per-class 2 --out /tmp/refine_runs
    python experiments/refinement.py multistart --fold 0 --mode dual --out /tmp/refine_runs
    python experiments/refinement.py tune --objective min_improvement --grid fine \
        --rule-file rule_min_improvement.json --out /tmp/refine_runs
    python experiments/refinement.py summary --rule-file rule_min_improvement.json --out /tmp/refine_runs
    python experiments/refinement.py pictures --out /tmp/refine_runs

(root: ``--root``, default ``$MMPARTIAL_DATA/shrec16`` or ``../shared/data/shrec16``.)
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mmpartial.align import RefineConfig, Refiner, cleanup_mask, x_from_mask  # noqa: E402
from mmpartial.multistart import multistart  # noqa: E402
from mmpartial.data.corrupt import corrupt_gt  # noqa: E402
from mmpartial.data.folds import fold_of, split  # noqa: E402
from mmpartial.data.shrec16 import list_cuts, load_sample  # noqa: E402
from mmpartial import scores  # noqa: E402
from mmpartial.settings import load  # noqa: E402

REPORT = REPO / "reports" / "refinement"  # summary.json and the PNGs (the runs go to --out)
CORRUPTIONS = ("erode3", "dilate3", "blob20")
_CORRUPTION_ARGS = {"erode3": {"kind": "erode", "rings": 3}, "dilate3": {"kind": "dilate", "rings": 3},
                    "blob20": {"kind": "blob", "fraction": 0.2}}


def default_root() -> Path:
    env = os.environ.get("MMPARTIAL_DATA")
    return Path(env) / "shrec16" if env else REPO.parent / "shared" / "data" / "shrec16"


# ----------------------------------------------------------------------------- corruptions

def corrupt(gt, F, mass, kind, seed=0, V=None):
    """Corrupted copy of the ground-truth mask: erode3, dilate3 or blob20 (20% of the area moved
    to a random connected blob outside the region; needs ``V``), by
    :func:`mmpartial.data.corrupt.corrupt_gt` (the evaluation's definition)."""
    if kind not in CORRUPTIONS:
        raise ValueError(kind)
    if kind == "blob20" and V is None:
        raise ValueError("blob20 grows its blobs by edge length: give V")
    return corrupt_gt(gt, V, F, mass, **_CORRUPTION_ARGS[kind], seed=seed)


# ----------------------------------------------------------------------------- runs

def _record(out: Path, rec: dict, u_full: np.ndarray):
    (out / "u").mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out / "u" / f"{rec['tag']}.npz", u_full=u_full.astype(np.float32))
    with open(out / "runs.jsonl", "a") as fh:
        fh.write(json.dumps(rec) + "\n")


def _done(out: Path) -> set:
    p = out / "runs.jsonl"
    if not p.exists():
        return set()
    return {json.loads(line)["tag"] for line in p.read_text().splitlines() if line.strip()}


def select_names(root, fold=None, train_of=None, per_class=None, names=None, interleave=False):
    all_names = list_cuts(root)
    if names:
        return names.split(",")
    if train_of is not None:
        chosen, _ = split(all_names, train_of)
    else:
        chosen = [n for n in all_names if fold_of(n) == fold]
    by_cls = {}
    for n in chosen:
        by_cls.setdefault(n.split("_")[1], []).append(n)
    if per_class:
        chosen = [n for v in by_cls.values() for n in v[:per_class]]
    elif interleave:
        # round-robin over classes: any prefix of the run is a class-balanced subset
        lists = list(by_cls.values())
        chosen = [v[i] for i in range(max(map(len, lists))) for v in lists if i < len(v)]
    return chosen


def cmd_corrupt(args):
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    done = _done(out)
    cfg = load(RefineConfig, args.config)
    names = select_names(args.root, args.fold, args.train_of, args.per_class, args.names)
    for name in names:
        s = load_sample(args.root, name)
        mass = scores.full_mass(s)
        r = None
        for kind in CORRUPTIONS:
            tag = f"corrupt_{kind}_{name}"
            if tag in done:
                continue
            r = r or Refiner(s.partial, s.full, cfg)
            seed = int(name.split("_")[-1]) * 10 + CORRUPTIONS.index(kind)
            init = corrupt(s.gt_full, s.full.F, mass, kind, seed=seed, V=s.full.V)
            x0 = x_from_mask(r.work.mask_to_work(init), cfg.x_in, cfg.x_out)
            res = r.run(x0)
            rec = {"tag": tag, "kind": kind, "name": name, "fold": fold_of(name), "cls": s.cls,
                   "init_iou": scores.iou(init, s.gt_full, mass), "iou": scores.iou(res.mask, s.gt_full, mass),
                   "cost": res.cost, "seconds": res.seconds, "eigen_seconds": res.eigen_seconds,
                   "n_iter": res.n_iter, "n_eval": res.n_eval}
            _record(out, rec, res.u_full)
            print(f"{tag}: IoU {rec['init_iou']:.3f} -> {rec['iou']:.3f} ({res.seconds:.1f} s)", flush=True)


def cmd_multistart(args):
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    done = _done(out)
    cfg = load(RefineConfig, args.config, {"mode": args.mode})
    names = select_names(args.root, args.fold, None, args.per_class, args.names, interleave=True)
    for name in names:
        tag = f"multistart_{args.mode}_{name}"
        if tag in done:
            continue
        s = load_sample(args.root, name)
        mass = scores.full_mass(s)
        refiner = Refiner(s.partial, s.full, cfg)
        res = multistart(s.partial, s.full, cfg, refiner=refiner)
        for d in res.starts:  # IoU of every continued start, to compare selection rules
            d["iou"] = scores.iou(refiner.to_mask(d["x"])[0], s.gt_full, mass)
        base = scores.trivial_baselines(s, n_draws=5)
        rec = {"tag": tag, "mode": args.mode, "name": name, "fold": fold_of(name), "cls": s.cls,
               "iou": scores.iou(res.mask, s.gt_full, mass), "cost": res.cost, "seconds": res.seconds,
               "eigen_seconds": res.eigen_seconds, "n_eval": res.n_eval,
               "all_ones_iou": base["all_ones_iou"], "random_region_iou": base["random_region_iou"],
               "starts": [{k: v for k, v in d.items() if k != "x"} for d in res.starts]}
        _record(out, rec, res.u_full)
        print(f"{tag}: IoU {rec['iou']:.3f} ({res.seconds:.1f} s)", flush=True)


# ----------------------------------------------------------------------------- tuning and summary

THRESHOLDS = (0.3, 0.4, 0.5, 0.6, 0.7)
FINE_THRESHOLDS = tuple(round(0.4 + 0.05 * i, 2) for i in range(9))  # 0.40, 0.45, ..., 0.80
UNTUNED_RULE = (0.5, 0.1, 0)  # the rule before tuning (threshold, min_component, rings)
MIN_COMPONENTS = (0.0, 0.1, 0.3, 0.6, 1.0)
RINGS = (-1, 0, 1)
GRIDS = {"coarse": THRESHOLDS, "fine": FINE_THRESHOLDS}
OBJECTIVES = {
    "mean": "maximise the mean refined IoU over all training runs",
    "min_improvement": "maximise min over corruption types of (mean refined IoU - mean initial IoU) on the "
                       "training runs; ties broken by the mean refined IoU",
}


def load_runs(out: Path, prefix: str) -> list:
    p = Path(out) / "runs.jsonl"
    recs = [json.loads(line) for line in p.read_text().splitlines() if line.strip()]
    return [r for r in recs if r["tag"].startswith(prefix)]


class _Samples:
    def __init__(self, root):
        self.root, self.cache = root, {}

    def get(self, name):
        if name not in self.cache:
            s = load_sample(self.root, name)
            self.cache[name] = (s, scores.full_mass(s))
        return self.cache[name]


def rule_ious(recs, out: Path, samples: _Samples, rule, sym: bool = False) -> list:
    """IoU of each run's mask under ``rule`` (with ``sym``: the better of GT and symmetric GT)."""
    th, mc, rings = rule
    ious = []
    for r in recs:
        s, mass = samples.get(r["name"])
        u = np.load(Path(out) / "u" / f"{r['tag']}.npz")["u_full"]
        mask = cleanup_mask(u < th, s.full.F, mass, mc, rings)
        if sym:
            ious.append(scores.best_of_sym(mask, s.gt_full, s.gt_full_sym, mass)["iou_best_of_sym"])
        else:
            ious.append(scores.iou(mask, s.gt_full, mass))
    return ious


def _rule_row(recs, ious, rule) -> dict:
    """Grid row: mean IoU over ``recs`` and, per corruption type, mean refined - mean initial IoU."""
    row = dict(zip(("threshold", "min_component", "rings"), rule))
    row["mean_iou"] = float(np.mean(ious))
    gain = {}
    for kind in CORRUPTIONS:
        idx = [i for i, r in enumerate(recs) if r["kind"] == kind]
        if idx:
            gain[kind] = float(np.mean([ious[i] for i in idx]) - np.mean([recs[i]["init_iou"] for i in idx]))
    row["gain"] = gain
    row["min_gain"] = min(gain.values())
    return row


def _objective_key(objective: str):
    """Sort key of a grid row under ``objective`` (larger is better)."""
    if objective == "mean":
        return lambda d: d["mean_iou"]
    return lambda d: (d["min_gain"], d["mean_iou"])


def tune_rule(recs, out, samples, objective: str = "mean", grid: str = "coarse") -> dict:
    """Grid search of (threshold, min_component, rings) over ``recs`` (training runs only) by
    ``objective`` (see OBJECTIVES)."""
    table = []
    for th in GRIDS[grid]:
        for mc in MIN_COMPONENTS:
            for rings in RINGS:
                rule = (th, mc, rings)
                table.append(_rule_row(recs, rule_ious(recs, out, samples, rule), rule))
    best = max(table, key=_objective_key(objective))
    return {"objective": objective, "objective_text": OBJECTIVES[objective], "grid_name": grid,
            "best": best, "grid": table}


def cmd_tune(args):
    out = Path(args.out)
    samples = _Samples(args.root)
    train = [r for r in load_runs(out, "corrupt_") if r["fold"] != args.fold]
    if not train:
        raise SystemExit(f"no training-fold runs (fold != {args.fold}) in {out}/runs.jsonl: run corrupt --train-of first")
    res = tune_rule(train, out, samples, args.objective, args.grid)
    res["tuned_on"] = sorted({r["name"] for r in train})
    res["n_runs"] = len(train)
    (out / args.rule_file).write_text(json.dumps(res, indent=1))
    print(json.dumps(res["best"]))


def _mean(xs):
    return float(np.mean(xs)) if len(xs) else None


def cmd_summary(args):
    """reports/refinement/summary.json from the runs (rule tuned on the training folds)."""
    out = Path(args.out)
    samples = _Samples(args.root)
    rule_file = out / args.rule_file
    if not rule_file.exists():
        cmd_tune(args)
    rule = json.loads(rule_file.read_text())
    best = rule["best"]
    tuned = (best["threshold"], best["min_component"], best["rings"])
    cfg = load(RefineConfig, args.config)
    untuned = UNTUNED_RULE
    summary = {"command": "python experiments/refinement.py {corrupt,multistart,tune,summary} "
                          "(see docs/refinement.md)",
               "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count()},
               "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(cfg).items()},
               "test_fold": args.fold,
               "mask_rule": {"untuned": dict(zip(("threshold", "min_component", "rings"), untuned)),
                             "tuned_on_training_folds": best, "tuned_on": rule["tuned_on"],
                             "n_training_runs": rule["n_runs"], "rule_file": args.rule_file,
                             "objective": rule.get("objective", "mean"),
                             "objective_text": rule.get("objective_text", OBJECTIVES["mean"]),
                             "grid": rule.get("grid_name", "coarse"),
                             "training_top10": sorted(rule["grid"], key=_objective_key(rule.get("objective", "mean")),
                                                      reverse=True)[:10]}}
    # the rule tuned with the other objective (if its file is there), reported beside the chosen one
    other_file = out / ("rule.json" if args.rule_file != "rule.json" else "rule_min_improvement.json")
    other = json.loads(other_file.read_text()) if other_file.exists() else None
    if other is not None:
        ob = other["best"]
        summary["mask_rule"]["other_objective"] = {
            "rule_file": other_file.name, "objective": other.get("objective", "mean"),
            "grid": other.get("grid_name", "coarse"), "best": ob}
        other_rule = (ob["threshold"], ob["min_component"], ob["rings"])
    test = [r for r in load_runs(out, "corrupt_") if r["fold"] == args.fold]
    corr, lines = {}, []
    for kind in CORRUPTIONS:
        rs = [r for r in test if r["kind"] == kind]
        if not rs:
            continue
        names = [r["name"] for r in rs]
        base = [scores.trivial_baselines(samples.get(n)[0], n_draws=5) for n in names]
        tuned_ious = rule_ious(rs, out, samples, tuned)
        lines += [{"shape": r["name"], "class": r["cls"], "fold": r["fold"], "corruption": kind,
                   "init_iou": r["init_iou"], "iou_tuned_rule": t, "iou_run_rule": r["iou"], "cost": r["cost"],
                   "seconds": r["seconds"], "n_iter": r["n_iter"], "all_ones_iou": b["all_ones_iou"],
                   "random_region_iou": b["random_region_iou"]} for r, t, b in zip(rs, tuned_ious, base)]
        corr[kind] = {
            "n_shapes": len(rs),
            "initial_mean_iou": _mean([r["init_iou"] for r in rs]),
            "refined_mean_iou_tuned_rule": _mean(tuned_ious),
            "refined_mean_iou_untuned_rule": _mean(rule_ious(rs, out, samples, untuned)),
            "improved_fraction_tuned_rule": _mean([t > r["init_iou"] for t, r in zip(tuned_ious, rs)]),
            # paired per-shape gain (refined - initial) of the tuned rule: mean and standard error
            "gain_tuned_rule": _mean([t - r["init_iou"] for t, r in zip(tuned_ious, rs)]),
            "gain_sem_tuned_rule": float(np.std([t - r["init_iou"] for t, r in zip(tuned_ious, rs)], ddof=1)
                                         / np.sqrt(len(rs))),
            "all_ones_mean_iou": _mean([b["all_ones_iou"] for b in base]),
            "random_region_mean_iou": _mean([b["random_region_iou"] for b in base]),
            "median_seconds": float(np.median([r["seconds"] for r in rs])),
        }
        if other is not None:
            corr[kind]["refined_mean_iou_other_objective_rule"] = _mean(rule_ious(rs, out, samples, other_rule))
    summary["corrupted_ground_truth"] = corr
    (REPORT / "per_shape.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines))
    ms = {}
    for mode in ("dual", "lbo", "si"):
        rs = load_runs(out, f"multistart_{mode}_")
        rs = [r for r in rs if r["fold"] == args.fold]
        if not rs:
            continue
        ms[mode] = {
            "n_shapes": len(rs), "shapes": [r["name"] for r in rs],
            "mean_iou_tuned_rule": _mean(rule_ious(rs, out, samples, tuned)),
            "mean_iou_untuned_rule": _mean(rule_ious(rs, out, samples, untuned)),
            "mean_iou_best_of_sym_tuned_rule": _mean(rule_ious(rs, out, samples, tuned, sym=True)),
            "mean_iou_if_selected_by_cost": _mean([min(r["starts"], key=lambda d: d["cost"])["iou"] for r in rs]),
            "mean_iou_if_selected_by_shot": _mean([min(r["starts"], key=lambda d: d["shot"])["iou"] for r in rs]),
            "mean_iou_oracle_best_continued_start": _mean([max(d["iou"] for d in r["starts"]) for r in rs]),
            "selection_note": "per-start IoUs use the mask rule in the config at run time",
            "chosen_start_kinds": {k: sum(1 for r in rs for d in r["starts"] if d["chosen"] and d["start"].startswith(k))
                                   for k in ("bump", "neg", "descriptor")},
            "all_ones_mean_iou": _mean([r["all_ones_iou"] for r in rs]),
            "random_region_mean_iou": _mean([r["random_region_iou"] for r in rs]),
            "median_seconds": float(np.median([r["seconds"] for r in rs])),
        }
    # the same subset for every mode, so modes compare on equal shapes
    if ms:
        common = set.intersection(*[set(v["shapes"]) for v in ms.values()])
        for mode, v in ms.items():
            rs = [r for r in load_runs(out, f"multistart_{mode}_") if r["name"] in common and r["fold"] == args.fold]
            v["common_subset"] = {"n_shapes": len(rs), "shapes": sorted(common),
                                  "mean_iou_tuned_rule": _mean(rule_ious(rs, out, samples, tuned)),
                                  "all_ones_mean_iou": _mean([r["all_ones_iou"] for r in rs]),
                                  "random_region_mean_iou": _mean([r["random_region_iou"] for r in rs])}
    summary["multistart"] = ms
    dest = REPORT / "summary.json"
    dest.write_text(json.dumps(summary, indent=1))
    print(json.dumps({k: summary[k] for k in ("corrupted_ground_truth", "multistart")}, indent=1))


def cmd_pictures(args):
    """PNG per shape: initial (corrupted) mask | refined mask | ground truth, on the full shape."""
    from mmpartial.viz import render_masks

    out = Path(args.out)
    samples = _Samples(args.root)
    rule_file = out / args.rule_file
    rule = json.loads(rule_file.read_text())["best"] if rule_file.exists() else None
    picks = (args.names.split(",") if args.names else
             ["cuts_dog_shape_1:erode3", "cuts_centaur_shape_4:dilate3", "cuts_wolf_shape_7:blob20"])
    recs = {r["tag"]: r for r in load_runs(out, "corrupt_")}
    written = []
    for pick in picks:
        name, kind = pick.split(":")
        tag = f"corrupt_{kind}_{name}"
        if tag not in recs:
            print(f"skip {tag}: not run")
            continue
        s, mass = samples.get(name)
        seed = int(name.split("_")[-1]) * 10 + CORRUPTIONS.index(kind)
        init = corrupt(s.gt_full, s.full.F, mass, kind, seed=seed, V=s.full.V)
        u = np.load(out / "u" / f"{tag}.npz")["u_full"]
        th, mc, rings = ((rule["threshold"], rule["min_component"], rule["rings"]) if rule else (0.5, 0.1, 0))
        refined = cleanup_mask(u < th, s.full.F, mass, mc, rings)
        V, F = s.full.V, s.full.F
        path = REPORT / f"{name}_{kind}.png"
        render_masks(path, [
            (V, F, init, f"initial ({kind}) IoU {scores.iou(init, s.gt_full, mass):.2f}"),
            (V, F, refined, f"refined IoU {scores.iou(refined, s.gt_full, mass):.2f}"),
            (V, F, s.gt_full, "ground truth"),
        ], title=name)
        written.append(str(path.relative_to(REPO)))
    print("\n".join(written))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    for name in ("corrupt", "multistart", "tune", "summary", "pictures"):
        q = sub.add_parser(name)
        q.add_argument("--root", type=Path, default=default_root())
        q.add_argument("--out", default="/tmp/refine_runs")
        q.add_argument("--config", default=None)
        q.add_argument("--fold", type=int, default=0)
        q.add_argument("--train-of", type=int, default=None)
        q.add_argument("--per-class", type=int, default=None)
        q.add_argument("--names", default=None)
        q.add_argument("--mode", default="dual")
        q.add_argument("--objective", choices=sorted(OBJECTIVES), default="mean",
                       help="tune: what the mask rule maximises on the training runs")
        q.add_argument("--grid", choices=sorted(GRIDS), default="coarse",
                       help="tune: thresholds 0.3-0.7 step 0.1 (coarse) or 0.4-0.8 step 0.05 (fine)")
        q.add_argument("--rule-file", default="rule.json",
                       help="tune writes / summary and pictures read <out>/<rule-file>")
    args = p.parse_args(argv)
    {"corrupt": cmd_corrupt, "multistart": cmd_multistart, "tune": cmd_tune, "summary": cmd_summary,
     "pictures": cmd_pictures}[args.cmd](args)


if __name__ == "__main__":
    main()
