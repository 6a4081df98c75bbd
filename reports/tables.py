"""README tables generated from committed JSON.

    python reports/tables.py            # rewrite every generated block of README.md
    python reports/tables.py --check    # exit 1 if a block differs from what its JSON gives

A generated block sits between ``<!-- table:NAME -->`` and ``<!-- /table:NAME -->`` in README.md;
``TABLES[NAME]`` renders it from the JSON file it names. ``tests/test_readme_tables.py`` runs the
check, so a README number cannot drift from its JSON.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
KINDS = ("cut", "holes", "scan", "mixed")


def _f(x) -> str:
    return "" if x is None else f"{x:.3f}"


def _baselines(b: dict) -> str:
    """"all-ones / random region" of a block with those keys (missing ones shown as the blank _f gives)."""
    return f"{_f(b.get('all_ones'))} / {_f(b.get('random_region'))}"


def _load(rel: str) -> dict:
    return json.loads((REPO / rel).read_text())


GEN_LABELS = {  # setting of reports/generalisation/summary.json -> README label
    "loso_network": "leave-one-subject-out model, network alone",
    "loso_zoomout": "leave-one-subject-out model + ZoomOut",
    "loso_dual": "leave-one-subject-out model + dual refinement (the previous default pipeline)",
    "loso_network_eiou": "leave-one-subject-out model, network alone, expected-IoU mask rule",
    "loso_zoomout_eiou_union": "leave-one-subject-out model, **the default pipeline** (expected-IoU mask ∪ ZoomOut)",
    "loso_v2_network": "second recipe (WKS, 48 pairs/subject, 3 epochs), leave-one-subject-out, network alone",
    "loso_v2_default": "second recipe, leave-one-subject-out, the default pipeline",
    "loso_v3_network": "third recipe (+ null shapes, stretch 0.15), leave-one-subject-out, network alone",
    "loso_v3_default": "third recipe, leave-one-subject-out, the default pipeline",
    "loso_v5_network": "fifth recipe (third, 12 epochs instead of 5), leave-one-subject-out, network alone",
    "loso_v5_default": "fifth recipe, leave-one-subject-out, the default pipeline before session 11",
    "loso_v5_default_views": "fifth recipe, leave-one-subject-out, the default pipeline with the single-view "
                             "step (scans placed by a rigid fit of camera views; session 11)",
    "loso_v5_default_gated": "fifth recipe, leave-one-subject-out, **the default pipeline** (session 11: the rigid "
                             "fit's image where the fit is tight, a single view's view, else the network)",
    "axiomatic_proposals": "the axiomatic search, region proposals (session 10's choice by cost; no network, nothing trained)",
    "axiomatic_fit": "the axiomatic search since session 15 (`--init multistart` without its view step: the proposal "
                     "the partial fits best rigidly, refined; no network)",
    "old_all_network": "previous default (`all.ckpt`, CUTS of all subjects), network alone",
    "shipped_network": "new default (all subjects' other draws and poses: not held out), network alone",
}


def generalisation() -> str:
    s = _load("reports/generalisation/summary.json")["settings"]
    first = next(iter(s.values()))
    rows = ["| setting (same 128 pairs) | mean IoU | " + " | ".join(KINDS) + " | worst subject |",
            "| --- | --- | " + " | ".join("---" for _ in KINDS) + " | --- |"]
    for key, label in (("all_ones_iou", "all-ones mask (baseline)"), ("random_region_iou", "random region (baseline)")):
        rows.append(f"| {label} | {_f(first[key])} | "
                    + " | ".join(_f(first["per_kind"].get(k, {}).get(key)) for k in KINDS) + " | |")
    for name, v in s.items():
        if v["n_pairs"] != first["n_pairs"]:  # a recipe run on fewer subjects: its own table
            continue
        kinds = [_f(v["per_kind"].get(k, {}).get("iou")) for k in KINDS]
        rows.append(f"| {GEN_LABELS.get(name, name)} | {_f(v['iou'])} | " + " | ".join(kinds)
                    + f" | {_f(v['min_subject_iou'])} |")
    return "\n".join(rows)


def generalisation_recipes() -> str:
    """Session-7 to -9 recipes against the third (and their parent) on the subjects each was run on (same pairs)."""
    s = _load("reports/generalisation/summary.json")["settings"]
    curves = _load("reports/generalisation/validation_curves.json")["best_val_iou"]
    rows = ["| leave-one-subject-out recipe | held out | best validation IoU (training side) | "
            "network alone (test) | default pipeline (test) | all-ones (test) |",
            "| --- | --- | --- | --- | --- | --- |"]

    def mean(setting, subjects, key="iou"):
        per = s[setting]["per_subject"]
        return sum(per[x][key] for x in subjects) / len(subjects)

    shown, printed = None, set()
    base = {"loso_v6": ("loso_v5", "fifth (12 epochs), same subjects"),  # a recipe's own parent, beside the third
            "loso_v7": ("loso_v5", "fifth (12 epochs), same subjects")}
    for recipe, label in (("loso_v4", "fourth: third + 12 procedural training subjects"),
                          ("loso_v5", "fifth: third, 12 epochs instead of 5"),
                          ("loso_v6", "sixth: fifth, width 128 instead of 64"),
                          ("loso_v7", "seventh: fifth, per-shape standardised inputs (`model.input_norm`)")):
        if f"{recipe}_network" not in s:
            continue
        subjects = sorted(s[f"{recipe}_network"]["per_subject"])
        pairs = [] if subjects == shown else [("loso_v3", "third (null shapes, stretch 0.15), same subjects")]
        pairs += [base[recipe]] if recipe in base else []
        pairs.append((recipe, label))
        shown = subjects
        for r, lab in pairs:
            if (r, tuple(subjects)) in printed:  # a parent already in the rows just above
                continue
            printed.add((r, tuple(subjects)))
            val = sum(curves[f"{r}/train/{x}"] for x in subjects) / len(subjects)
            rows.append(f"| {lab} | {', '.join(subjects)} | {_f(val)} | {_f(mean(r + '_network', subjects))} | "
                        f"{_f(mean(r + '_default', subjects))} | {_f(mean(r + '_network', subjects, 'all_ones_iou'))} |")
    return "\n".join(rows)


def synthetic() -> str:
    s = _load("reports/generalisation/synthetic/summary.json")["settings"]
    first = next(iter(s.values()))["mean"]
    rows = ["| `make_benchmark(seed=0)`, 12 pairs, default model | mean IoU |", "| --- | --- |",
            f"| all-ones mask (baseline) | {_f(first['all_ones_iou'])} |",
            f"| random region (baseline) | {_f(first['random_region_iou'])} |"]
    for name, label in (("network", "network alone"), ("zoomout", "network features + ZoomOut"),
                        ("dual", "network + dual refinement (the previous default pipeline)"),
                        ("default", "the default pipeline before session 11 (expected-IoU mask ∪ ZoomOut)"),
                        ("gated", "the default pipeline of session 11 (the rigid view step first, then the above)"),
                        ("gated12", "the default pipeline of session 12 (the same, coarse meshes fitted on "
                                    "densified copies)"),
                        ("gated13", "the default pipeline of session 13 (the gate's own threshold where the full "
                                    "shape is fitted densified)"),
                        ("articulated", "session 12's candidate, not adopted: the piecewise-rigid refinement's image "
                                        "where it scores <= 0.0914 (lost on CUTS: README session-12 table)"),
                        ("adapted", "the default pipeline with template adaptation (session 14, `--adapt`: the network "
                                    "fine-tuned on engine partials of each full shape first; an option)")):
        if name in s:
            rows.append(f"| {label} | {_f(s[name]['mean']['iou'])} |")
    so = "reports/generalisation/synthetic_second_opinion/summary.json"
    if (REPO / so).is_file():
        m = _load(so)["settings"]["second_opinion"]["mean"]
        ra = REPO / "reports/generalisation/synthetic_rigid_agreement/summary.json"
        bold = "" if ra.is_file() else "**"
        rows.append(f"| {bold}the default pipeline {'of sessions 16-19' if ra.is_file() else 'since session 16'}{bold} (step 7: "
                    f"the axiomatic search's region where it fits tightly and better; `ONLY_NEW=1 bash "
                    f"reports/generalisation/synthetic.sh`) | {_f(m['iou'])} |")
        if ra.is_file():
            m = json.loads(ra.read_text())["settings"]["rigid_agreement"]["mean"]
            rows.append(f"| **the default pipeline since session 20** (and the rigid fit's image where the network's "
                        f"features agree along its map; `ONLY_NEW=2 bash reports/generalisation/synthetic.sh`) | {_f(m['iou'])} |")
    return "\n".join(rows)


def generalisation_subjects() -> str:
    s = _load("reports/generalisation/summary.json")["settings"]
    names = [n for n in ("loso_network", "loso_zoomout", "loso_dual", "loso_zoomout_eiou_union") if n in s]
    subjects = sorted(s[names[0]]["per_subject"]) if names else []
    rows = ["| subject | " + " | ".join(names) + " | all-ones | random region |",
            "| --- | " + " | ".join("---" for _ in names) + " | --- | --- |"]
    for sub in subjects:
        first = s[names[0]]["per_subject"][sub]
        rows.append(f"| {sub} | " + " | ".join(_f(s[n]["per_subject"].get(sub, {}).get("iou")) for n in names)
                    + f" | {_f(first['all_ones_iou'])} | {_f(first['random_region_iou'])} |")
    return "\n".join(rows)


def demo() -> str:
    rows = ["| `mmpartial demo` | IoU | network alone | all-ones | random region | wall time |",
            "| --- | --- | --- | --- | --- | --- |"]
    for mode, label in (("network", "--init network"), ("multistart", "--init multistart"),
                        ("adapted", "--init network --adapt"), ("image", "--second-opinion image")):
        path = REPO / "reports" / "demo" / f"{mode}.json"
        if not path.is_file():
            continue
        d = json.loads(path.read_text())
        alone = (d.get("init_scores") or {}).get("iou")
        b = d["baselines"]
        rows.append(f"| `{label}` | **{_f(d['iou'])}** | {_f(alone)} | {_f(b['all_ones_iou'])} | "
                    f"{_f(b['random_region_iou'])} | {d['total_seconds']:.0f} s |")
    return "\n".join(rows)


def solver() -> str:
    d = _load("bench/results/hamiltonian_solve.json")["summary"]
    rows = ["| repeated Hamiltonian solve, k = 20, both metrics (`bench/hamiltonian_solve.py`) | speed-up vs baseline "
            "(geometric mean, worst case) | max relative eigenvalue difference |", "| --- | --- | --- |"]
    for key, label in (("coarse", "about 1.5k vertices"), ("full", "10k vertices")):
        for strat in ("ldl_v0+check (default)", "cholespy_v0+check (previous default)"):
            v = d[f"{key}/{strat}"]
            rows.append(f"| {label}, {strat} | {v['geomean_speedup_vs_baseline']:.2f}× "
                        f"({v['min_speedup_vs_baseline']:.2f}×) | {v['max_rel_diff_to_baseline']:.1e} |")
    return "\n".join(rows)


def train_subnormal() -> str:
    """Training step with and without the subnormal floor (bench/results/train_subnormal.json)."""
    d = _load("bench/results/train_subnormal.json")
    t = d["train_step"]
    return "\n".join([f"| training step, one pair, from `{d['weights']}` (`{d['command']}`) | with the floor (now) | "
                      "before | speed-up |", "| --- | --- | --- | --- |",
                      f"| median over {t['floor']['n']} steps each, interleaved | {t['floor']['median_s']:.3f} s | "
                      f"{t['plain_exp']['median_s']:.3f} s | {d['speedup']:.2f}x |"])


def spectral_calibration() -> str:
    """The true region's spectral bias and a calibrated cost (reports/eval/nested/spectral_calibration*.json)."""
    cal = _load("reports/eval/nested/spectral_calibration.json")
    ev = _load("reports/eval/nested/spectral_calibration_eval.json")
    st = ev["settings"]
    rows = [f"| nested validation (calibration on {cal['n']} pairs, evaluation on {ev['n']} others) | mean IoU | median s |",
            "| --- | --- | --- |"]
    labels = {"network": "network alone (threshold mask)",
              "dual": "network + dual refinement (the cost as it is)",
              "dual_scale": "network + dual, targets scaled by 1 + mean bias (the rule's variant)",
              "dual_bias": "network + dual, targets scaled per index by 1 + b_i",
              "dual_weights": "network + dual, inverse-variance weights 1 / s_i^2",
              "dual_calibrated": "network + dual, both per-index corrections",
              "dual_from_truth": "dual from the true region, the cost as it is",
              "dual_scale_from_truth": "dual from the true region, targets scaled by 1 + mean bias"}
    for key, label in labels.items():
        rows.append(f"| {label} | {_f(st[key]['iou'])} | {st[key]['median_seconds']:.1f} |")
    for key, label in (("all_ones_iou", "all-ones mask (baseline)"), ("random_region_iou", "random region (baseline)")):
        rows.append(f"| {label} | {_f(ev[key])} | |")
    cuts = _load("reports/eval/nested/spectral_calibration_cuts.json")
    for d, where in ((cal, f"validation calibration pairs ({cal['n']})"), (cuts, f"CUTS shapes of folds 1, 2 ({cuts['n']}; diagnostic)")):
        m = d["metrics"]
        rows.append(f"| true region's residual lambda_i / mu_i - 1 on {where}: mean bias LBO, SI; mean std LBO, SI | "
                    f"{m['lbo']['mean_bias']:.3f}, {m['si']['mean_bias']:.3f}; {m['lbo']['mean_std']:.3f}, "
                    f"{m['si']['mean_std']:.3f} | |")
    rows.append(f"| CUTS shapes of folds 1, 2 ({cuts['n']}; diagnostic): dual from the true region, the cost as it is | "
                f"{_f(cuts['dual_from_truth_iou'])} | |")
    return "\n".join(rows)


def onnx() -> str:
    """Network inference per pair, torch eager vs onnxruntime (bench/results/onnx.json)."""
    d = _load("bench/results/onnx.json")
    rows = [f"| network alone per SHREC'16 pair, default model, {d['threads']} thread (`{d['command']}`) | pairs | "
            "onnxruntime | torch eager | torch eager / onnxruntime | before the subnormal floor: onnxruntime | "
            "before: torch eager |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for label, key in (("working resolution", "working"), ("original meshes (about 10k / 5k vertices)", "native")):
        m = d["median"][key]
        rows.append(f"| {label} | {m['n_pairs']} | {m['onnxruntime_s'] * 1e3:.0f} ms | {m['torch_eager_s'] * 1e3:.0f} ms | "
                    f"{m['ratio_torch_over_ort']:.2f} | {m['onnxruntime_plain_exp_s'] * 1e3:.0f} ms | "
                    f"{m['torch_eager_plain_exp_s'] * 1e3:.0f} ms |")
    return "\n".join(rows)


def density() -> str:
    """Paper Fig. 8 under the nested protocol, from reports/eval/nested/density.json (per-shape records beside it)."""
    s = _load("reports/eval/nested/density.json")["settings"]
    pct = ("100", "50", "25", "10")
    rows = ["| vertices kept (120 shapes, nested checkpoints) | 100 % | 50 % | 25 % | 10 % | 10 % minus 100 % |",
            "| --- | --- | --- | --- | --- | --- |"]
    for name, label in (("network-alone", "network alone"), ("learned-zoomout", "network features + ZoomOut"),
                        ("learned-dual", "network + dual refinement"),
                        ("default-pipeline", "the default pipeline before session 11 (expected-IoU mask ∪ ZoomOut; not re-run with the view step)")):
        v = s.get(name, {})
        if not v:
            continue
        drop = v.get("10", {}).get("drop_from_100_same_shapes")
        rows.append(f"| {label} | " + " | ".join(_f(v[p]["iou"]) if p in v else "" for p in pct)
                    + f" | {'' if drop is None else f'{-drop:+.3f}'} |")
    base = s["network-alone"]
    rows.append("| all-ones mask (baseline) | " + " | ".join(_f(base[p]["all_ones_iou"]) if p in base else ""
                                                          for p in pct) + " | |")
    rows.append("| random region (baseline) | " + " | ".join(_f(base[p]["random_region_iou"]) if p in base else ""
                                                          for p in pct) + " | |")
    return "\n".join(rows)


def refinement() -> str:
    d = _load("reports/refinement/summary.json")["corrupted_ground_truth"]
    rows = ["| initial mask | initial mean IoU | refined mean IoU | gain ± s.e. | shapes improved |",
            "| --- | --- | --- | --- | --- |"]
    for key, label in (("erode3", "eroded by 3 rings"), ("dilate3", "dilated by 3 rings"),
                       ("blob20", "20 % of the area moved to a wrong blob")):
        v = d[key]
        gain, sem = v["gain_tuned_rule"], v["gain_sem_tuned_rule"]
        refined = _f(v["refined_mean_iou_tuned_rule"])
        noise = abs(gain) < 2 * sem
        refined = refined if noise else f"**{refined}**"
        n = v["n_shapes"]
        rows.append(f"| {label} | {_f(v['initial_mean_iou'])} | {refined} | {gain:+.3f} ± {sem:.3f}"
                    + (" (within noise)" if noise else "") + f" | {round(v['improved_fraction_tuned_rule'] * n)} / {n} |")
    return "\n".join(rows)


def tosca() -> str:
    d = _load("reports/tosca/summary.json")["per_descriptor"]
    rows = ["| descriptor (k = 20, alpha = 0.33) | 1-NN accuracy | mAP | separation ratio |",
            "| --- | --- | --- | --- |"]
    best_nn, best_map = max(v["nn_accuracy"] for v in d.values()), max(v["map"] for v in d.values())
    for key, label in (("lbo", "LBO only"), ("si", "SI-LBO only"), ("both", "both (dual spectrum)"),
                       ("sfm", "self functional map")):
        v = d[key]
        nn = f"**{_f(v['nn_accuracy'])}**" if v["nn_accuracy"] == best_nn else _f(v["nn_accuracy"])
        mp = f"**{_f(v['map'])}**" if v["map"] == best_map else _f(v["map"])
        rows.append(f"| {label} | {nn} | {mp} | {_f(v['separation'])} |")
    return "\n".join(rows)


def stopping() -> str:
    d = _load("reports/refinement/stopping.json")
    a, b = d["settings"]["iter150"], d["settings"]["stall10"]
    rows = [f"| network + dual refinement, all {d['n_shapes']} CUTS shapes | mean IoU | median iterations | "
            "median refinement time |", "| --- | --- | --- | --- |"]
    for v, label in ((a, "caps only (150 iterations)"), (b, "stall rule (default): < 0.1 % over 10 iterations")):
        rows.append(f"| {label} | {_f(v['mean_iou'])} | {v['median_iterations']:.0f} | {v['median_refine_s']:.1f} s |")
    diff = d["stall_minus_iter150"]
    rows.append("")
    rows.append(f"Per shape the rule changes the IoU by {diff['worst_shape']:+.3f} to {diff['best_shape']:+.3f}; the "
                f"network alone scores {_f(a['mean_init_iou'])} on the same shapes.")
    return "\n".join(rows)


def cost_vs_truth() -> str:
    d = _load("reports/refinement/cost_vs_truth.json")["settings"]
    rows = ["| CUTS, 120 shapes, network mask + dual refinement | refined IoU | network IoU | cost fell | "
            "IoU rose | P(IoU rose, cost fell) | P(IoU rose, cost did not fall) | truth cheaper than network mask | "
            "truth cheaper than refined | rank corr. (cost drop, IoU gain) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for v in d.values():
        rows.append(f"| {v['label']} | {_f(v['iou'])} | {_f(v['init_iou'])} | {v['refined_cheaper_than_initial']} | "
                    f"{v['iou_gain']} | {_f(v['p_gain_if_cheaper'])} | {_f(v['p_gain_if_not'])} | "
                    f"{v['truth_cheaper_than_initial']} | {v['truth_cheaper_than_refined']} | "
                    f"{v['spearman_cost_ratio_vs_gain']:+.2f} |")
    return "\n".join(rows)


def multistart_selection() -> str:
    """Selection rules of the full multi-start (reports/eval/multistart/selection.json)."""
    d = _load("reports/eval/multistart/selection.json")
    val, cuts = d["sets"]["validation"], d["sets"].get("cuts", {"n": 0, "rules": {}})
    chosen = d["chosen_on_validation"]
    rows = [f"| which converged start is chosen (41 starts, full search) | nested validation, {val['n']} pairs "
            f"| CUTS, {cuts['n']} shapes |", "| --- | --- | --- |"]

    def row(label, key):
        rows.append(f"| {label} | {_f(val['rules'].get(key))} | {_f(cuts['rules'].get(key))} |")

    row("SHOT descriptors on eigenfunctions (the paper; the default)", "shot")
    row("lowest final cost", "cost")
    row("lowest binary-mask cost", "mask_cost")
    row("most agreement with the other starts' masks", "consensus")
    row(f"best on validation of 25 rules: rank sum of {chosen.replace('+', ' + ')}", chosen)
    for key, label in (("oracle_iou", "the best start (uses the ground truth: an upper bound)"),
                       ("all_ones_iou", "all-ones mask (baseline)")):
        rows.append(f"| {label} | {_f(val[key])} | {_f(cuts.get(key))} |")
    return "\n".join(rows)


def refine_k() -> str:
    """Dual refinement with k = 20 vs 40 eigenvalues per metric (reports/eval/nested/refine_k.json)."""
    d = _load("reports/eval/nested/refine_k.json")
    st = d["settings"]
    rows = [f"| nested validation, {d['n']} pairs, `{d['checkpoint']}` | mean IoU | median s | better / worse than the network by 0.01 |",
            "| --- | --- | --- | --- |"]
    for key, label in (("network", "network alone (threshold mask)"), ("zoomout", "network features + ZoomOut"),
                       ("dual_k20", "network + dual refinement, k = 20 per metric (the default)"),
                       ("dual_k40", "network + dual refinement, k = 40 per metric")):
        v = st[key]
        counts = f"{v['better_than_network_by_0.01']} / {v['worse_than_network_by_0.01']}" if key.startswith("dual") else ""
        rows.append(f"| {label} | {_f(v['iou'])} | {v['median_seconds']:.1f} | {counts} |")
    rows += [f"| all-ones mask (baseline) | {_f(d['all_ones_iou'])} | | |",
             f"| random region (baseline) | {_f(d['random_region_iou'])} | | |"]
    return "\n".join(rows)


def train_fit() -> str:
    """The leave-one-subject-out network on its own training pairs (reports/generalisation/train_fit.json)."""
    d = _load("reports/generalisation/train_fit.json")
    rows = ["| leave-one-subject-out model (recipe_subject), on its own training engine pairs | pairs | network alone | all-ones |",
            "| --- | --- | --- | --- |"]
    for m, v in d["per_model"].items():
        rows.append(f"| `{m}` | {v['n']} | {_f(v['iou'])} | {_f(v['all_ones_iou'])} |")
    return "\n".join(rows)


def symmetry_flips() -> str:
    """Mirror repair by orientation and an axiomatic map (reports/generalisation/symmetry_flips.json)."""
    d = _load("reports/generalisation/symmetry_flips.json")
    m = d["mean_iou"]
    rows = [f"| training-side validation, {d['n_pairs']} pairs (model {', '.join(d['models'])}) | as found | "
            "mirrored by the full shape's symmetry | keep the better-oriented map | better of the two by IoU (bound) |",
            "| --- | --- | --- | --- | --- |",
            f"| network features + ZoomOut | {_f(m['zoomout'])} | {_f(m['zoomout_mirrored'])} | "
            f"{_f(m['zoomout_orientation_rule'])} | {_f(m['zoomout_oracle'])} |",
            f"| the default pipeline (expected-IoU mask ∪ ZoomOut) | {_f(m['pipeline'])} | {_f(m['pipeline_mirrored'])} | "
            f"{_f(m['pipeline_orientation_rule'])} | {_f(m['pipeline_oracle'])} |",
            f"| axiomatic map (WKS + orientation functional map + ZoomOut, no network) | {_f(m['axiomatic_wks'])} | | | |",
            f"| all-ones mask (baseline) | {_f(m['all_ones'])} | | | |",
            f"| random region (baseline) | {_f(m['random_region'])} | | | |"]
    return "\n".join(rows)


def region_spectra() -> str:
    """Exact region spectra: selection among the multi-start's starts and greedy descent
    (reports/eval/multistart/region_spectra.json, region_descent.json)."""
    sel = _load("reports/eval/multistart/region_spectra.json")["sets"]["validation"]
    runs = _load("reports/eval/multistart/region_descent.json")["runs"]
    rows = ["| nested validation pairs (engine cuts of the null shapes) | pairs | IoU before | IoU after | "
            "median cost after / the truth's cost | all-ones |", "| --- | --- | --- | --- | --- | --- |",
            f"| choose among the 41 converged starts by SHOT (the paper) | {sel['n']} | | "
            f"{_f(sel['rules']['shot'])} | | {_f(sel['all_ones_iou'])} |",
            f"| choose by the regions' exact spectra | {sel['n']} | | {_f(sel['rules']['region_spectra'])} | "
            f"(truth cheaper than every start in {sel['truth_cheaper_than_every_start']}) | {_f(sel['all_ones_iou'])} |",
            f"| best rank sum with it (region LBO + SHOT + consensus) | {sel['n']} | | "
            f"{_f(sel['rules']['region_lbo+shot+consensus'])} | | {_f(sel['all_ones_iou'])} |"]
    labels = {"validation-shot": "descend the exact cost from the SHOT choice (k 20, 1500 vertices)",
              "validation-oracle": "descend from the best start (k 20, 1500 vertices)",
              "validation-truth": "descend from **the true region** (k 20, 1500 vertices)",
              "validation-truth-k40": "descend from the true region (k 40, 1500 vertices)",
              "validation-truth-n4000": "descend from the true region (k 20, 4000 vertices)"}
    for key, label in labels.items():
        if key in runs:
            v = runs[key]
            rows.append(f"| {label} | {v['n']} | {_f(v['init_iou'])} | {_f(v['iou'])} | "
                        f"{_f(v['median_cost_over_truth_cost'])} | {_f(v['all_ones_iou'])} |")
    return "\n".join(rows)


def _records(rel: str) -> list[dict]:
    return [json.loads(line) for line in (REPO / rel).read_text().splitlines() if line.strip()]


def cuts_nested() -> str:
    """The CUTS table under the nested protocol beside the historical checkpoints (same code), with
    the counts of shapes a refinement moved by more than 0.01, all from the per-shape records."""
    rows = _records("reports/eval/nested/per_shape.jsonl")
    by = {}
    for r in rows:
        by.setdefault((r["protocol"], r["setting"]), {})[r["shape"]] = r
    out = ["| setting (120 shapes) | nested: mean IoU | fold 0 | fold 1 | fold 2 | historical checkpoints (test-fold "
           "selection), same code | better / worse than the network mask by > 0.01 (nested; historical) |",
           "| --- | --- | --- | --- | --- | --- | --- |"]
    first = by[("nested", "network-alone")]
    for key, label in (("all_ones_iou", "all-ones mask (baseline)"), ("random_region_iou", "random region (baseline)")):
        vals = [r[key] for r in first.values()]
        folds = [_f(sum(r[key] for r in first.values() if r["fold"] == k) /
                    sum(1 for r in first.values() if r["fold"] == k)) for k in (0, 1, 2)]
        out.append(f"| {label} | {_f(sum(vals) / len(vals))} | " + " | ".join(folds) + " | | |")

    def counts(protocol, setting):
        net, ref = by[(protocol, "network-alone")], by[(protocol, setting)]
        better = sum(ref[n]["iou"] > net[n]["iou"] + 0.01 for n in ref)
        worse = sum(ref[n]["iou"] < net[n]["iou"] - 0.01 for n in ref)
        return f"{better} / {worse}"

    for setting, label in (("network-alone", "network mask alone"), ("learned-zoomout", "network features + ZoomOut"),
                           ("learned-dual", "network + dual-spectra refinement"),
                           ("learned-dual-nested", "network + dual, refinement settings re-chosen on the nested "
                                                   "validation (`configs/refine/nested.yaml`)"),
                           ("learned-dual-fullres", "network + dual at full resolution (`n_work: null`, session 7)")):
        if ("nested", setting) not in by:
            continue
        nested, hist = by[("nested", setting)], by.get(("test_fold", setting))
        folds = [_f(sum(r["iou"] for r in nested.values() if r["fold"] == k) /
                    sum(1 for r in nested.values() if r["fold"] == k)) for k in (0, 1, 2)]
        cnt = "" if setting == "network-alone" else counts("nested", setting) + (
            f"; {counts('test_fold', setting)}" if hist else "")
        old = _f(sum(r["iou"] for r in hist.values()) / len(hist)) if hist else ""
        out.append(f"| {label} | {_f(sum(r['iou'] for r in nested.values()) / len(nested))} | " + " | ".join(folds)
                   + f" | {old} | {cnt} |")
    for setting, label in (("network-alone", "network mask alone"), ("learned-zoomout", "network features + ZoomOut"),
                           ("learned-dual", "network + dual-spectra refinement")):
        rs = by.get(("nested_redesign", setting))
        if not rs or len(rs) != len(by[("nested", "network-alone")]):
            continue  # the design the nested validation chose (reports/eval/nested/redesign.sh), once complete
        folds = [_f(sum(r["iou"] for r in rs.values() if r["fold"] == k) /
                    sum(1 for r in rs.values() if r["fold"] == k)) for k in (0, 1, 2)]
        cnt = "" if setting == "network-alone" else counts("nested_redesign", setting)
        out.append(f"| nested design choice (no match score): {label} | {_f(sum(r['iou'] for r in rs.values()) / len(rs))}"
                   " | " + " | ".join(folds) + f" | | {cnt} |")
    return "\n".join(out)


MULTISTART_ROWS = (  # setting of reports/eval/multistart, label, paper's number
    ("multistart-dual", "41 starts, dual (20 + 20), the default search before session 10 (5 screening iterations, 2 continued)",
     "≈ 0.75"),
    ("multistart-lbo", "41 starts, LBO only (40), default search", "0.71"),
    ("multistart-si", "41 starts, SI only (40), default search", "0.70"),
    ("multistart-dual-wide", "41 starts, dual, wider search (10 screening iterations, 6 continued)", "≈ 0.75"),
    ("multistart-dual-full", "41 starts, dual, full search (every start to convergence)", "≈ 0.75"),
    ("multistart-lbo-full", "41 starts, LBO only (40), full search", "0.71"),
    ("multistart-si-full", "41 starts, SI only (40), full search", "0.70"),
    ("proposals-dual", "region proposals, dual (the default search of sessions 10-14): 200 ranked by cost, 8 refined, "
     "the lowest final cost", "≈ 0.75"),
    ("proposals-lbo", "region proposals, LBO only (40)", "0.71"),
    ("proposals-si", "region proposals, SI only (40)", "0.70"),
    ("proposals-fit-dual", "**region proposals, dual, the default since session 15**: of the 10 cheapest, the best "
     "rigid fit of the partial, refined", "≈ 0.75"),
    ("proposals-fit-lbo", "region proposals by rigid fit, LBO only (40)", "0.71"),
    ("proposals-fit-si", "region proposals by rigid fit, SI only (40)", "0.70"),
)
SAME_BUDGET_DUAL = {"multistart-lbo": "multistart-dual", "multistart-si": "multistart-dual",
                    "multistart-lbo-full": "multistart-dual-full", "multistart-si-full": "multistart-dual-full",
                    "proposals-lbo": "proposals-dual", "proposals-si": "proposals-dual",
                    "proposals-fit-lbo": "proposals-fit-dual", "proposals-fit-si": "proposals-fit-dual"}


def _same_shapes_mean(other: dict, mine: list, mean) -> str:
    """Mean IoU of setting ``other`` ({shape: row}) on the shapes of ``mine``; "" unless it has them all."""
    same = [other[r["shape"]] for r in mine if r["shape"] in other]
    return mean(same, "iou") if mine and len(same) == len(mine) else ""


def cuts_multistart() -> str:
    """The axiomatic multi-start on CUTS from its per-shape records (reports/eval/multistart)."""
    rows = _records("reports/eval/multistart/per_shape.jsonl")
    out = ["| setting (no network) | shapes | mean IoU | fold 0 | fold 1 | fold 2 | 41-start dual search (5 screening iterations), same shapes "
           "| dual at the same search budget, same shapes | all-ones, same shapes | true region cheaper than the chosen "
           "one | median s | paper |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    by = {}
    for r in rows:
        by.setdefault(r["setting"], {})[r["shape"]] = r

    def mean(rs, key):
        return _f(sum(r[key] for r in rs) / len(rs)) if rs else ""

    for setting, label, paper in MULTISTART_ROWS:
        mine = [r for r in rows if r["setting"] == setting]
        if not mine:
            continue
        folds = [mean([r for r in mine if r["fold"] == k], "iou") for k in (0, 1, 2)]
        cheaper = sum(r["gt_mask_cost"] < r["mask_cost"] for r in mine if r.get("gt_mask_cost") is not None)
        secs = sorted(r["seconds"] for r in mine)
        ref, budget = (_same_shapes_mean(by.get(other, {}), mine, mean)
                       for other in ("multistart-dual", SAME_BUDGET_DUAL.get(setting)))
        out.append(f"| {label} | {len(mine)} | {mean(mine, 'iou')} | " + " | ".join(folds) + f" | {ref} | {budget}"
                   + f" | {mean(mine, 'all_ones_iou')} | {cheaper} / {len(mine)} | {secs[len(secs) // 2]:.0f} | {paper} |")
    return "\n".join(out)


def axiomatic_gated() -> str:
    """The shipped axiomatic path (gated view step, then region proposals) on all 120 CUTS shapes,
    beside region proposals alone on the same shapes (reports/eval/multistart): session 13's (the
    session-10 choice by cost) and session 15's (the choice by rigid fit, the default)."""
    records = _records("reports/eval/multistart/per_shape.jsonl")
    by = {}
    for r in records:
        by.setdefault(r["setting"], {})[r["shape"]] = r

    def mean(values):
        values = list(values)
        return _f(sum(values) / len(values)) if values else ""

    def folds(rows, key=lambda r: r["iou"]):
        return " | ".join(mean(key(r) for r in rows if r["fold"] == k) for k in (0, 1, 2))

    sys.path.insert(0, str(REPO))
    from experiments.proposals import rule_iou

    rule = _load("reports/eval/multistart/proposals.json")["chosen"]["rule"]  # all 120 in the experiment's records
    alone_then = {r["name"]: {"iou": rule_iou(r, rule)} for r in _records("reports/eval/multistart/proposals_per_pair.jsonl")
                  if r["set"] == "cuts"}
    then = list(by.get("proposals-dual-gated", {}).values())
    now = list(by.get("proposals-fit-dual-gated", {}).values())
    alone_now = by.get("proposals-fit-dual", {})
    rows = now or then
    out = [f"| CUTS, no network ({len(rows)} shapes) | mean IoU | fold 0 | fold 1 | fold 2 |", "| --- | --- | --- | --- | --- |",
           f"| all-ones mask (baseline) | {mean(r['all_ones_iou'] for r in rows)} | | | |",
           f"| random region (baseline) | {mean(r['random_region_iou'] for r in rows)} | | | |"]
    for label, alone in (("region proposals alone, session 10's choice (by cost; `proposals.json`'s rule)", alone_then),
                         ("region proposals alone, session 15's choice (by rigid fit; `proposals-fit-dual`)", alone_now)):
        if alone and all(r["shape"] in alone for r in rows):
            out.append(f"| {label} | {mean(alone[r['shape']]['iou'] for r in rows)} | "
                       f"{folds(rows, lambda r: alone[r['shape']]['iou'])} |")
    if then:
        out.append(f"| session 13: the gated rigid view step, then the session-10 proposals "
                   f"(`run.sh proposals-dual-gated`) | {mean(r['iou'] for r in then)} | {folds(then)} |")
    if now:
        out.append(f"| **what `mmpartial localize --init multistart` runs** (session 15): the gated rigid view step, then "
                   f"the proposals chosen by rigid fit (`run.sh proposals-fit-dual-gated`) | {mean(r['iou'] for r in now)} | "
                   f"{folds(now)} |")
    placed = [r for r in rows if r.get("views_region")]
    if placed and alone_then:
        out.append(f"| the {len(placed)} shapes the view step placed: session-10 proposals alone / gated | "
                   f"{mean(alone_then[r['shape']]['iou'] for r in placed)} / {mean(r['iou'] for r in placed)} | | | |")
    return "\n".join(out)


def proposals_fit() -> str:
    """Second opinions for the proposal search (session 15): the unrefined studies and the library's
    search on the 64 training-side validation pairs, and CUTS (reports) where it was run."""
    fit, sig, bnd = (_load(f"reports/eval/multistart/{n}.json") for n in ("proposals_fit", "proposals_metric",
                                                                        "proposals_boundary"))
    stage2 = _load("reports/eval/multistart/proposals_fit_refine.json")
    cuts = [r for r in _records("reports/eval/multistart/per_shape.jsonl") if r["setting"] == "proposals-fit-dual"]
    sys.path.insert(0, str(REPO))
    from experiments.proposals import rule_iou

    old = [r for r in _records("reports/eval/multistart/proposals_per_pair.jsonl") if r["set"] == "cuts"]

    def cell(rows):
        return _f(sum(rows) / len(rows)) if rows else ""

    def stage1(d, rule):
        return [_f(d["all"][rule]), _f(d["sets"]["validation"]["rules"][rule]), _f(d["sets"]["poses"]["rules"][rule])]

    def stage2_row(k):
        return [_f(stage2["all"][k]), _f(stage2["sets"]["validation"][k]), _f(stage2["sets"]["poses"][k])]

    sv, bv = sig["verdict"]["abs"]["best_rule"], bnd["verdict"]["best_rule"]
    rows = [("all-ones mask (baseline)", [_f(stage2["all"]["all_ones"]), _f(stage2["sets"]["validation"]["all_ones"]),
                                          _f(stage2["sets"]["poses"]["all_ones"])],
             cell([r["all_ones"] for r in old])),
            ("the cheapest proposal, not refined", stage1(fit, "cost"), cell([rule_iou(r, "proposal") for r in old])),
            ("session 10's choice (`proposal_select: cost`): the 8 cheapest refined, the lowest final cost",
             stage2_row("cost"), cell([rule_iou(r, "refined_cost@8") for r in old])),
            (f"intrinsic distance signature, unrefined (`{sv}`; below its bar)", stage1(sig, sv), ""),
            (f"boundary loops and length, unrefined (`{bv}`; below its bar)", stage1(bnd, bv), ""),
            ("rigid fit of the partial, unrefined, the study's code (`fit@10`; met its bar)", stage1(fit, "fit@10"), ""),
            ("rigid fit, unrefined, the library's search (`proposal_select: fit`)", stage2_row("fit"), ""),
            ("**rigid fit, refined (`proposal_select: fit-refined`; chosen, the default)**", stage2_row("fit-refined"),
             cell([r["iou"] for r in cuts]) if len(cuts) == 120 else "")]
    out = ["| choice among the proposals | validation, 64 pairs (chooses) | nested cuts (32) | TOSCA pose cuts (32) "
           "| CUTS, 120 shapes (reports) |", "| --- | --- | --- | --- | --- |"]
    out += [f"| {label} | " + " | ".join(v) + f" | {c} |" for label, v, c in rows]
    return "\n".join(out)


def dual_after_zoomout() -> str:
    """The dual refinement started from ZoomOut's mask (reports/eval/nested/dual_after_zoomout.json)."""
    d = _load("reports/eval/nested/dual_after_zoomout.json")
    st = d["settings"]
    rows = [f"| nested validation, {d['n']} pairs (`{d['checkpoint']}`) | mean IoU | better / worse than ZoomOut by > 0.01 | "
            "true region cheaper than the refined mask | median s |", "| --- | --- | --- | --- | --- |"]
    labels = {"network": "network mask alone (threshold)", "zoomout": "network features + ZoomOut",
              "zo_dual": "ZoomOut, then the dual refinement (defaults)",
              "zo_dual_safeguard": "ZoomOut, then dual, kept only if the binary mask's cost falls (safeguard)",
              "zo_dual_fine": "ZoomOut, then dual with k = 40 per metric at 4000 working vertices",
              "zo_dual_fine_safeguard": "ZoomOut, then dual, k = 40 at 4000 vertices, with the safeguard"}
    for key, label in labels.items():
        v = st[key]
        counts = (f"{v['better_than_zoomout_by_0.01']} / {v['worse_than_zoomout_by_0.01']}" if "better_than_zoomout_by_0.01" in v else "")
        cheaper = f"{v['truth_cheaper_than_refined']} / {d['n']}" if "truth_cheaper_than_refined" in v else ""
        rows.append(f"| {label} | {_f(v['iou'])} | {counts} | {cheaper} | {v['median_seconds']:.1f} |")
    for key, label in (("all_ones_iou", "all-ones mask (baseline)"), ("random_region_iou", "random region (baseline)")):
        rows.append(f"| {label} | {_f(d[key])} | | | |")
    return "\n".join(rows)


def descriptor_robustness() -> str:
    """Nearest-neighbour matching by input descriptor (reports/generalisation/descriptor_robustness.json)."""
    d = _load("reports/generalisation/descriptor_robustness.json")
    sets = d["sets"]
    names = [k for k in sets["synthetic"] if k != "n"]
    rows = [f"| descriptor / channel standardisation | procedural subjects ({sets['synthetic']['n']} pairs): mean distance | "
            f"within {d['radius']} | real subjects' TOSCA poses ({sets['engine']['n']} pairs): mean distance | within {d['radius']} |",
            "| --- | --- | --- | --- | --- |"]
    for k in names:
        a, b = sets["synthetic"][k], sets["engine"][k]
        rows.append(f"| {k.replace('/', ', ')} | {_f(a['mean_distance'])} | {_f(a['within'])} | {_f(b['mean_distance'])} | "
                    f"{_f(b['within'])} |")
    return "\n".join(rows)


def multistart_coverage() -> str:
    """SHOT choice and oracle against the number of farthest-point centres (reports/eval/multistart/coverage.json)."""
    d = _load("reports/eval/multistart/coverage.json")
    sets = d["sets"]
    ns = sets["validation"]["n_centres"]
    show = [i for i, n in enumerate(ns) if n in (1, 2, 3, 5, 8, 10)]
    rows = ["| full search, first n centres (4 n + 1 starts) | " + " | ".join(f"n = {ns[i]}" for i in show) + " |",
            "| --- |" + " --- |" * len(show)]
    for key, label in (("validation", "nested validation"), ("cuts", "CUTS")):
        v = sets[key]
        for crit, what in (("shot", "SHOT choice"), ("oracle", "best start by ground truth (bound)")):
            rows.append(f"| {label} ({v['n']}), {what} | " + " | ".join(_f(v[crit][i]) for i in show) + " |")
    return "\n".join(rows)


def si_noise() -> str:
    """The dual refinement's targets with and without the engine's noise (reports/eval/nested/si_noise.json)."""
    d = _load("reports/eval/nested/si_noise.json")
    sets = d["sets"]
    rows = [f"| curvature smoothing (`RefineConfig.curvature_smoothing`) | procedural subjects ({sets['synthetic']['n']}): "
            f"LBO shift | SI shift | SI shift, scans | real subjects' poses ({sets['engine']['n']}): LBO shift | SI shift | "
            "SI shift, scans |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for t in d["smoothing"]:
        cells = []
        for key in ("synthetic", "engine"):
            v = sets[key]["by_smoothing"][str(t)]
            cells += [_f(v["lbo"]), _f(v["si"]), _f(v["per_kind"]["scan"]["si"])]
        rows.append(f"| {t:g}{' (the paper)' if t == 0 else ''} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def multistart_boundary() -> str:
    """Choosing among the converged starts by boundary length (reports/eval/multistart/boundary.json)."""
    d = _load("reports/eval/multistart/boundary.json")
    v = d["validation"]
    labels = {"boundary": "boundary length nearest the partial's", "boundary_cal": "calibrated boundary length",
              "area": "area", "shot": "SHOT"}
    rows = [f"| which converged start (41, full search; nested validation, {v['n']} pairs) | mean IoU |", "| --- | --- |",
            f"| SHOT (the paper's choice; this run) | {_f(v['shot'])} |"]
    for rule, iou in v["rules"].items():
        parts = [labels.get(c, c) for c in rule.split("+")]
        rows.append(f"| {parts[0] if len(parts) == 1 else 'rank sum: ' + ' + '.join(parts)} | {_f(iou)} |")
    rows += [f"| best start by ground truth (bound) | {_f(v['oracle'])} |", f"| all-ones mask (baseline) | {_f(v['all_ones'])} |",
             f"| calibration b of the calibrated length (median truth / partial on these pairs) | {d['b']:.2f} |"]
    return "\n".join(rows)


def proposals() -> str:
    """Region proposals ranked by cost as the axiomatic search (reports/eval/multistart/proposals.json)."""
    d = _load("reports/eval/multistart/proposals.json")
    v, c = d["sets"]["validation"], d["sets"]["cuts"]
    ms = _load("reports/eval/multistart/selection.json")["sets"]
    labels = {"proposal": "the cheapest proposal, not refined"}
    for k in (1, 3, 5, 8):
        labels[f"refined_cost@{k}"] = f"the {k} cheapest refined, lowest final cost"
        labels[f"refined_mask_cost@{k}"] = f"the {k} cheapest refined, lowest binary-mask cost (refined or not)"
    chosen = d["chosen"]["rule"]
    rows = [f"| proposals (about 200 binary regions of the partial's area) | nested validation, {v['n']} pairs (chooses) | "
            f"CUTS, {c['n']} shapes (reports) |", "| --- | --- | --- |"]
    for rule, label in labels.items():
        mark = " **(chosen)**" if rule == chosen else ""
        rows.append(f"| {label}{mark} | {_f(v['rules'][rule])} | {_f(c['rules'][rule])} |")
    sharp = _load("reports/eval/multistart/proposals_sharp.json")
    sv, sc = sharp["sets"]["validation"], sharp["sets"].get("cuts", {})
    for rule, label in (("sharp", "the 20 cheapest re-ranked by the sharper cost (k = 40, 4000 vertices), not refined"),
                        ("sharp_refined", "the same, refined")):
        rows.append(f"| {label} (`proposals_sharp.json`; no CUTS run: below the +0.02 bar) | {_f(sv[rule])} | "
                    f"{_f(sc.get(rule))} |")
    rows += [f"| best candidate by ground truth (bound) | {_f(v['bounds']['oracle_candidates'])} | "
             f"{_f(c['bounds']['oracle_candidates'])} |",
             f"| best of the 8 refined by ground truth (bound) | {_f(v['bounds']['oracle_refined'])} | "
             f"{_f(c['bounds']['oracle_refined'])} |",
             f"| the paper's 41 starts, each to convergence, SHOT (`selection.json`, the same pairs) | "
             f"{_f(ms['validation']['rules']['shot'])} | {_f(ms['cuts']['rules']['shot'])} |",
             f"| all-ones mask (baseline) | {_f(v['all_ones'])} | {_f(c['all_ones'])} |",
             f"| random region (baseline) | {_f(v['random_region'])} | {_f(c['random_region'])} |",
             f"| median seconds a pair, one process: the paper's full search | {ms['validation']['median_seconds']:.1f} | "
             f"{ms['cuts']['median_seconds']:.1f} |",
             f"| median seconds a pair, one process: the chosen rule | {v['median_seconds']['refine 8']:.1f} | "
             f"{c['median_seconds']['refine 8']:.1f} |"]
    return "\n".join(rows)


def refine_mode_noise() -> str:
    """Dual against LBO-only refinement with and without noise (reports/eval/nested/refine_mode_noise.json)."""
    d = _load("reports/eval/nested/refine_mode_noise.json")
    labels = {"off": "shipped model's mask alone (threshold)", "zoomout": "+ ZoomOut", "dual": "+ dual refinement (20 + 20)",
              "lbo": "+ LBO-only refinement (40)"}
    levels = sorted(d["noise"], key=float)
    kinds = sorted(d["noise"][levels[0]]["per_kind"])
    head = " | ".join(f"noise {float(lv):g}: mean | " + " | ".join(kinds) for lv in levels)
    n = d["noise"][levels[0]]["n"]
    rows = [f"| same {n} validation pairs, drawn without / with noise | {head} |",
            "| --- |" + " --- |" * (len(levels) * (1 + len(kinds)))]
    for key, label in labels.items():
        cells = []
        for lv in levels:
            v = d["noise"][lv]
            cells += [_f(v["iou"][key])] + [_f(v["per_kind"][k][key]) for k in kinds]
        rows.append(f"| {label} | " + " | ".join(cells) + " |")
    cells = []
    for lv in levels:
        cells += [_f(d["noise"][lv]["all_ones_iou"])] + [""] * len(kinds)
    rows.append("| all-ones mask (baseline) | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def area_weight() -> str:
    """The dual refinement with a stronger area term (reports/eval/nested/area_weight.json)."""
    d = _load("reports/eval/nested/area_weight.json")
    sets = d["sets"]
    kinds = sorted(sets["noisy"]["by_weight"][str(d["weights"][0])]["per_kind"])
    rows = [f"| dual refinement, area weight | noisy validation ({sets['noisy']['n']}): mean IoU | " +
            " | ".join(f"{k}: IoU (region / truth area)" for k in kinds) +
            f" | nested validation, clean cuts ({sets['clean']['n']}): mean IoU |", "| --- |" + " --- |" * (len(kinds) + 2)]
    for w in d["weights"]:
        v, c = sets["noisy"]["by_weight"][str(w)], sets["clean"]["by_weight"][str(w)]
        cells = [f"{_f(v['per_kind'][k]['iou'])} ({v['per_kind'][k]['area_over_truth']:.2f})" for k in kinds]
        rows.append(f"| {w:g}{' (default)' if w == 1 else ''} | {_f(v['iou'])} | " + " | ".join(cells) + f" | {_f(c['iou'])} |")
    rows.append(f"| network mask alone (the start) | {_f(sets['noisy']['network_iou'])} |" + " |" * len(kinds) +
                f" {_f(sets['clean']['network_iou'])} |")
    return "\n".join(rows)


def dual_acceptance() -> str:
    """Accepting the dual refinement by its agreement with the network's mask (reports/eval/nested/dual_acceptance.json)."""
    d = _load("reports/eval/nested/dual_acceptance.json")
    sets = d["sets"]
    names = [k for k in ("validation", "cuts") if k in sets]
    label = {"validation": "nested validation", "cuts": "CUTS, nested checkpoints"}
    rows = ["| refined mask kept if its IoU with the network's mask >= tau | " +
            " | ".join(f"{label[k]} ({sets[k]['n']}): mean IoU | refined kept" for k in names) + " |",
            "| --- |" + " --- | --- |" * len(names)]
    for t in d["taus"]:
        what = {0.0: "0 (always: the plain refinement)"}.get(t, "never (the network's mask)" if t > 1 else f"{t:g}")
        if t == d["chosen_tau"]:
            what += " (chosen on validation)"
        rows.append(f"| {what} | " + " | ".join(f"{_f(sets[k]['by_tau'][str(t)])} | {sets[k]['refined_kept'][str(t)]}"
                                                for k in names) + " |")
    rows.append("| all-ones mask (baseline) | " + " | ".join(f"{_f(sets[k]['all_ones_iou'])} | " for k in names) + " |")
    return "\n".join(rows)


def dual_area_cut() -> str:
    """The dual refinement's mask at the partial's area (reports/eval/nested/dual_area_cut.json)."""
    d = _load("reports/eval/nested/dual_area_cut.json")
    noisy, clean = d["sets"]["noisy"], d["sets"]["clean"]
    kinds = sorted(noisy["per_kind"])
    rows = [f"| mask of the dual refinement | noisy validation ({noisy['n']}) | " + " | ".join(kinds) +
            f" | nested validation, clean cuts ({clean['n']}) |", "| --- |" + " --- |" * (len(kinds) + 2)]
    labels = {"network": "network mask alone (the start)", "threshold": "threshold u < 0.65 (default)",
              "area": "the partial's area, highest quality", "grow": "the partial's area, grown connected"}
    for key, label in labels.items():
        rows.append(f"| {label} | {_f(noisy[key])} | " + " | ".join(_f(noisy["per_kind"][k][key]) for k in kinds) +
                    f" | {_f(clean[key])} |")
    return "\n".join(rows)


def tta_resolution() -> str:
    """Network probabilities averaged over working resolutions (reports/eval/nested/tta_resolution.json)."""
    d = _load("reports/eval/nested/tta_resolution.json")
    sets = d["sets"]
    label = {"procedural": "procedural subjects (never seen)", "noisy": "real and procedural subjects, noisy",
             "clean": "nested validation, clean cuts"}
    rows = ["| network alone, training-side validation | one pass: threshold | average of 3: threshold | one pass: expected-IoU "
            "| average of 3: expected-IoU | all-ones |", "| --- | --- | --- | --- | --- | --- |"]
    for k, v in sets.items():
        rows.append(f"| {label[k]} ({v['n']}) | {_f(v['one_threshold'])} | {_f(v['avg_threshold'])} | {_f(v['one_eiou'])} | "
                    f"{_f(v['avg_eiou'])} | {_f(v['all_ones_iou'])} |")
    return "\n".join(rows)


def dual_from_truth() -> str:
    """The dual refinement started from the true region, per kind (reports/eval/nested/dual_from_truth.json)."""
    d = _load("reports/eval/nested/dual_from_truth.json")
    rows = [f"| dual from the true region, noisy validation ({d['n']}) | mean IoU | region / truth area (median) | "
            "refined mask cheaper than the truth |", "| --- | --- | --- | --- |"]
    for k, v in d["per_kind"].items():
        rows.append(f"| {k} ({v['n']}) | {_f(v['iou'])} | {v['median_area_over_truth']:.2f} | "
                    f"{v['refined_cheaper_than_truth']} / {v['n']} |")
    rows.append(f"| all | {_f(d['iou'])} | | |")
    return "\n".join(rows)


def dual_after_default() -> str:
    """The dual refinement from the default pipeline's region (reports/eval/nested/dual_after_default.json)."""
    d = _load("reports/eval/nested/dual_after_default.json")
    sets = d["sets"]
    label = {"procedural": "procedural subjects", "noisy": "noisy pairs", "clean": "clean nested cuts"}
    rows = ["| region | " + " | ".join(f"{label[k]} ({v['n']})" for k, v in sets.items()) + " |",
            "| --- |" + " --- |" * len(sets)]
    for key, lab in (("default", "the default pipeline (expected-IoU mask ∪ ZoomOut)"),
                     ("then_dual", "then the dual refinement"), ("then_dual_union", "then dual, ∪ the default region"),
                     ("all_ones", "all-ones mask (baseline)")):
        rows.append(f"| {lab} | " + " | ".join(_f(v[key]) for v in sets.values()) + " |")
    return "\n".join(rows)


def proposals_ood(path: str = "reports/eval/nested/proposals_ood.json", labels: dict | None = None) -> str:
    """The proposal search out of distribution, alone and beside the network (reports/eval/nested/proposals_ood.json;
    session 15's with the rigid-fit choice and the view step: proposals_fit_ood.json, :func:`proposals_fit_ood`)."""
    d = _load(path)
    sets = d["sets"]
    label = {"procedural": "procedural subjects", "noisy": "noisy pairs", "clean": "clean nested cuts"}
    kinds = ("cut", "holes", "scan", "mixed")
    head = " | ".join(f"{label[k]} ({v['n']})" for k, v in sets.items())
    rows = [f"| region | {head} | per kind, procedural + noisy: " + " / ".join(kinds) + " |",
            "| --- |" + " --- |" * (len(sets) + 1)]
    labels = labels or {"default": "the default pipeline (expected-IoU mask ∪ ZoomOut)",
                        "proposals": "the proposal search (`--init multistart`, no network)"}
    for key, lab in (("default", labels["default"]), ("proposals", labels["proposals"]),
                     ("cheaper", "the one of lower binary-mask cost"), ("union", "both regions"),
                     ("all_ones", "all-ones mask (baseline)"), ("random_region", "random region (baseline)")):
        per = []
        for k in kinds:
            cells = [(v["per_kind"][k]["n"], v["per_kind"][k][key]) for s_, v in sets.items()
                     if s_ != "clean" and k in v["per_kind"]]
            per.append(_f(sum(n * x for n, x in cells) / sum(n for n, _ in cells)) if cells else "")
        rows.append(f"| {lab} | " + " | ".join(_f(v[key]) for v in sets.values()) + " | " + " / ".join(per) + " |")
    return "\n".join(rows)


def proposals_fit_ood() -> str:
    """Session 15: the rigid-fit axiomatic search beside the network (reports/eval/nested/proposals_fit_ood.json)."""
    return proposals_ood("reports/eval/nested/proposals_fit_ood.json", {
        "default": "the default pipeline (view step, else expected-IoU mask ∪ ZoomOut)",
        "proposals": "`--init multistart` (view step, else the proposals chosen by rigid fit; no network)"})


def second_opinion() -> str:
    """Session 16: the rigid fit chooses between the default pipeline's and the axiomatic search's region
    (reports/eval/nested/default_or_proposals{,_gated}.json; per pair beside them)."""
    choose, conf = _load("reports/eval/nested/default_or_proposals.json"), _load("reports/eval/nested/default_or_proposals_gated.json")
    tau = conf["tau"]
    chosen_all = {**choose["all"], "gated": conf["choosing_set"]["by_tau"][str(tau)]}  # tau's own set: overall only
    cols = [("choosing pairs (100)", chosen_all), *[(f"{k} ({v['n']})", v) for k, v in choose["sets"].items()],
            ("confirmation pairs (100)", conf["all"]), *[(f"{k} ({v['n']})", v) for k, v in conf["sets"].items()]]
    rows = ["| region | " + " | ".join(c for c, _ in cols) + " |", "| --- |" + " --- |" * len(cols)]
    labels = [("default", "the default pipeline before session 16 (view step, else expected-IoU mask ∪ ZoomOut)"),
              ("proposals", "`--init multistart` (view step, else the proposal search; no network)"),
              ("better_fit", "the one the partial fits better rigidly (`default_or_proposals.py`; bar +0.02 and each set >= -0.005)"),
              ("gated", f"**the search's region where it fits better and within tau = {tau:.2f}** (tau chosen on the choosing pairs; bar on the confirmation pairs +0.01 and each set >= -0.005)"),
              ("all_ones", "all-ones mask (baseline)"), ("random_region", "random region (baseline)")]
    for key, label in labels:
        rows.append(f"| {label} | " + " | ".join(_f(c[key]) if key in c else "" for _, c in cols) + " |")
    rows.append("| pairs the view step placed (the same region in every row) | " +
                " | ".join(str(c["placed_by_view_step"]) for _, c in cols) + " |")
    return "\n".join(rows)


def second_opinion_image() -> str:
    """Session 17: step 7 with the fitted partial's image (reports/eval/nested/second_opinion_image.json)."""
    d = _load("reports/eval/nested/second_opinion_image.json")
    e, f, t = d["earlier"], d["fresh"], d["tau"]
    cols = [(f"session 16's pairs ({e['all']['n']})", e["all"]), *[(f"{k} ({v['n']})", v) for k, v in e["per_kind"].items()],
            (f"fresh pairs ({f['all']['n']})", f["all"]), *[(f"{k} ({v['n']})", v) for k, v in f["sets"].items()]]
    rows = ["| step 7's region | " + " | ".join(c for c, _ in cols) + " |", "| --- |" + " --- |" * len(cols)]
    for key, label in (("default", "the pipeline without step 7 (view step, else expected-IoU mask ∪ ZoomOut)"),
                       ("proposals", "the axiomatic search's region (session 16's step 7)"),
                       ("image", "the image of the partial fitted onto the search's region (the same pairs taken; `--second-opinion image`)"),
                       ("all_ones", "all-ones mask (baseline)"), ("random_region", "random region (baseline)")):
        rows.append(f"| {label} | " + " | ".join(_f(c[key]) for _, c in cols) + " |")
    rows.append("| pairs step 7 takes (fit better and <= 0.10) | " + " | ".join(str(c["taken"]) for _, c in cols) + " |")
    rows.append("| on those pairs: without step 7 / search's region / image | " + " | ".join(
        "" if not c["taken_only"] else "{} / {} / {}".format(*(_f(c["taken_only"][k]) for k in ("default", "proposals", "image")))
        for _, c in cols) + " |")
    if "fresh" in t:
        rows.append(f"| the image with the bound chosen on session 16's pairs, {t['tau_image']:.2f} (adopted: "
                    f"{'yes' if t['adopted'] else 'no'}) | {_f(t['earlier_by_tau'][str(t['tau_image'])])} |"
                    + " |" * (len(e["per_kind"])) + f" {_f(t['fresh']['image_at_tau'])} | "
                    + " | ".join(_f(t["fresh"]["sets"][k]["image_at_tau"]) for k in f["sets"]) + " |")
    return "\n".join(rows)


def loso_second_opinion() -> str:
    """Step 7 on LOSO test pairs of the subjects run (reports/generalisation/loso_second_opinion.json)."""
    d = _load("reports/generalisation/loso_second_opinion.json")
    groups = [("all", d["all"]), *d["per_subject"].items(), *d["per_kind"].items()]
    rows = ["| LOSO test pairs, fifth recipe retrained (`" + d["command"] + "`) | " +
            " | ".join(f"{k} ({g['n']})" for k, g in groups) + " |", "| --- |" + " --- |" * len(groups)]
    for key, label in (("off", "the default pipeline without step 7 (retrained model)"),
                       ("proposals", "with step 7 (same model; the default of sessions 16-18)"),
                       ("taken", "pairs where step 7 took the search's region"),
                       ("committed_default", "the committed session-11 default, session 8's checkpoints (`loso_v5_default_gated`)"),
                       ("all_ones_iou", "all-ones mask (baseline)"), ("random_region_iou", "random region (baseline)")):
        rows.append(f"| {label} | " + " | ".join(str(g[key]) if key == "taken" else _f(g[key]) for _, g in groups) + " |")
    lf = REPO / "reports/generalisation/loose_features.json"
    if lf.is_file():
        lo = json.loads(lf.read_text())["loso"]
        new = [lo["all"], *(lo["per_subject"][s] for s in d["per_subject"]), *(lo["per_kind"][k] for k in d["per_kind"])]
        ra = REPO / "reports/generalisation/rigid_agreement.json"
        bold = "" if ra.is_file() else "**"
        rows.insert(4, f"| {bold}the default pipeline {'of' if ra.is_file() else 'since'} session 19{bold} (step 7, and a loosely "
                       f"fitted single view's camera by its fit and the network's features; `loose_features.json`, "
                       f"{lo['rerun_pairs']['n']} pairs re-run) | " + " | ".join(_f(g["after"]) for g in new) + " |")
        if ra.is_file():
            lo = json.loads(ra.read_text())["loso"]
            new = [lo["all"], *(lo["per_subject"][s] for s in d["per_subject"]), *(lo["per_kind"][k] for k in d["per_kind"])]
            rows.insert(5, f"| **the default pipeline since session 20** (and the rigid fit's image where the network's features "
                           f"agree along its map; `rigid_agreement.json`, {lo['rerun_pairs']['n']} pairs re-run, {lo['placed']} "
                           f"placed by it) | " + " | ".join(_f(g["after"]) for g in new) + " |")
    return "\n".join(rows)


def second_opinion_speed() -> str:
    """The default pipeline with and without step 7, timed in one run (bench/results/second_opinion.json)."""
    d = _load("bench/results/second_opinion.json")
    m, n = d["median"], len(d["shapes"])
    return "\n".join([
        f"| `{d['command'].strip()}` ({n} CUTS pairs the view step does not place, shipped model, 1 thread, medians) | "
        "seconds a pair |", "| --- | --- |",
        f"| the default pipeline (with step 7, the second opinion) | {m['default_s']:.1f} |",
        f"| the same with `second_opinion: off` (baseline, same run) | {m['off_s']:.1f} |",
        f"| step 7 alone (the axiomatic search and two rigid fits) | {m['step_s']:.1f} |",
        f"| ratio, default / off | {m['ratio_default_over_off']:.2f} |"]
        + ([f"| the same with `second_opinion: image` (session 17's option; {sum(r['taken'] for r in d['shapes'])} of "
            f"{n} pairs taken) / ratio to the default | {m['image_s']:.1f} / {m['ratio_image_over_default']:.2f} |"]
           if "image_s" in m else []))


def multistart_speed() -> str:
    """The axiomatic searches timed in one run (bench/results/multistart.json)."""
    d = _load("bench/results/multistart.json")
    sm, n = d["summary"], len(d["shapes"])
    rows = [f"| axiomatic search, {n} CUTS shapes (`{d['command']}`) | median s a shape | mean IoU | "
            "ratio to the proposal search's time |", "| --- | --- | --- | --- |"]
    labels = {"default": "region proposals, the default since session 15 (the best rigid fit of the 10 cheapest, refined)"
              if "cost" in sm else "region proposals (session 10's default; refinements in 2 processes)",
              "cost": "region proposals, session 10's choice (the 8 cheapest refined in 2 processes, the lowest final cost)",
              "balls": "the paper's 41 starts, truncated (5 screening iterations, 2 continued; one process)",
              "full": "the paper's 41 starts, each to convergence, SHOT (2 processes)"}
    for key, label in labels.items():
        if key not in sm:  # a result written before the setting existed
            continue
        rows.append(f"| {label} | {sm[key]['median_seconds']:.1f} | {_f(sm[key]['mean_iou'])} | "
                    f"{sm[key]['median_seconds'] / sm['default']['median_seconds']:.2f} |")
    rows.append(f"| all-ones mask (baseline) | | {_f(sm['mean_all_ones_iou'])} | |")
    return "\n".join(rows)


def multistart_network_choice() -> str:
    """The full multi-start's starts chosen by agreement with the network (reports/eval/nested/multistart_network_choice.json)."""
    d = _load("reports/eval/nested/multistart_network_choice.json")
    kinds = sorted(d["per_kind"])
    rows = [f"| procedural subjects, never seen ({d['n']} pairs) | mean IoU | " + " | ".join(kinds) + " |",
            "| --- | --- |" + " --- |" * len(kinds)]
    for key, label in (("network", "network mask alone (threshold)"), ("default", "the default pipeline"),
                       ("shot", "full multi-start, SHOT's choice"),
                       ("network_choice", "full multi-start, the start that agrees best with the network"),
                       ("oracle", "full multi-start, best start by ground truth (bound)"),
                       ("all_ones", "all-ones mask (baseline)")):
        rows.append(f"| {label} | {_f(d[key])} | " + " | ".join(_f(d["per_kind"][k][key]) for k in kinds) + " |")
    return "\n".join(rows)


def scan_views() -> str:
    """The single-view step chosen on training-side validation (reports/eval/nested/scan_views.json)."""
    d = _load("reports/eval/nested/scan_views.json")
    n = d["n"]
    rows = [f"| region (share s: the partial's single-view share) | procedural + noisy ({n['procedural'] + n['noisy']}) "
            f"| their scans ({d['per_kind']['scan']['n']}) | clean nested cuts ({n['clean']}) "
            "| pairs taken: cut / holes / scan / mixed |",
            "| --- | --- | --- | --- | --- |"]
    for key, lab in (("default", "the default pipeline before session 11"), ("all_ones", "all-ones mask (baseline)")):
        rows.append(f"| {lab} | {_f(d[key]['procedural+noisy'])} | {_f(d[key]['scan'])} | {_f(d[key]['clean'])} | |")
    for name, g in d["grid"].items():
        region, share = name.split("@")
        lab = (f"{'fitted camera' + chr(39) + 's view' if region == 'view' else 'near the fitted partial'} where "
               f"s >= {share}, else the default" + (" **(chosen)**" if name == d["chosen"] else ""))
        det = " / ".join(str(g["detected"][k]) for k in ("cut", "holes", "scan", "mixed"))
        rows.append(f"| {lab} | {_f(g['procedural+noisy'])} | {_f(g['scan'])} | {_f(g['clean'])} | {det} |")
    return "\n".join(rows)


def rigid_gate() -> str:
    """The rigid fit's image as the region: fresh validation (rigid_region.json, rigid_gate.json)."""
    g, r = _load("reports/eval/nested/rigid_gate.json"), _load("reports/eval/nested/rigid_region.json")
    kinds = ("cut", "holes", "scan", "mixed")
    rows = [f"| region, fresh training-side validation | all ({g['all']['n']}) | new procedural subjects "
            f"({g['per_set']['procedural2']['n']}) | real TOSCA poses ({g['per_set']['real']['n']}) | "
            + " | ".join(kinds) + f" | clean nested cuts ({g['clean_cuts']['n']}) |",
            "| --- |" + " --- |" * (4 + len(kinds))]

    def line(label, key, clean):
        cells = [g["all"][key], g["per_set"]["procedural2"][key], g["per_set"]["real"][key],
                 *[g["per_kind"][k][key] for k in kinds]]
        rows.append(f"| {label} | " + " | ".join(_f(c) for c in cells) + f" | {_f(clean)} |")

    line("the pipeline with the single-view step (before the gate)", "current", g["clean_cuts"]["default"])
    line("the rigid fit's image for every pair (rigid_region.py; not adopted: +0.02 < 0.03)", "rigid",
         r["clean_cuts"]["rigid"])
    line(f"**the gate** (the rigid image where the fit score <= {g['tau']:.4f}, else the above; adopted)", "gated",
         g["clean_cuts"]["gated"])
    line("all-ones mask (baseline)", "all_ones", None)
    rows.append(f"| pairs the gate placed by the rigid image | {g['all']['taken']} | "
                f"{g['per_set']['procedural2']['taken']} | {g['per_set']['real']['taken']} | "
                + " | ".join(str(g["per_kind"][k]["taken"]) for k in kinds) + " | |")
    return "\n".join(rows)


def _run_rows(d: dict, label: str, ten_label: str) -> list:
    """A CUTS run's row (mean IoU and per fold) and, where it has one, its 10 % row (mean and drop)."""
    rows = [f"| {label} | {_f(d['all']['iou'])} | " + " | ".join(_f(d["per_fold"][f]["iou"]) for f in "012") + " |"]
    t = d.get("ten_percent")
    if t:
        rows.append(f"| {ten_label} | {_f(t['iou'])} / {-t['drop_from_100_same_shapes']:+.3f} | | | |")
    return rows


def cuts_gated() -> str:
    """CUTS with the default pipeline since session 11 (reports/eval/nested/views_gated.json)."""
    d = _load("reports/eval/nested/views_gated.json")
    rows = ["| CUTS, nested checkpoints (120 shapes) | mean IoU | fold 0 | fold 1 | fold 2 |", "| --- | --- | --- | --- | --- |"]
    for key, label in (("all_ones_iou", "all-ones mask (baseline)"), ("random_region_iou", "random region (baseline)"),
                       ("before", "the default pipeline before session 11 (expected-IoU mask ∪ ZoomOut)"),
                       ("iou", "the default pipeline of sessions 12-15 (the rigid view step first; session 12: full "
                               "shapes fitted undecimated up to 12 000 vertices, coarse meshes densified; session 13: the "
                               "gate's own threshold on densified full shapes, which changes nothing at full resolution)")):
        rows.append(f"| {label} | {_f(d['all'][key])} | " + " | ".join(_f(d["per_fold"][f][key]) for f in "012") + " |")
    if (REPO / "reports/eval/nested/views_second_opinion.json").is_file():
        so = _load("reports/eval/nested/views_second_opinion.json")
        rows += _run_rows(so, "the default pipeline of sessions 16-18 (then the axiomatic search's second opinion, step 7; "
                          "`OUT=runs/eval/nested-gated/second-opinion bash reports/eval/nested/views_gated.sh --jobs 2 "
                          f"--second_opinion proposals`; `views_second_opinion.json`; {so['second_opinion']['taken']} "
                          f"shapes taken: {_f(so['second_opinion']['taken_iou'])} against "
                          f"{_f(so['second_opinion']['taken_previous_iou'])})",
                          "the same with the full shapes at 10 % of their vertices (`DECIMATE=0.1`, same command) / "
                          "10 % minus 100 %, same shapes")
    ra = None
    lf = REPO / "reports/generalisation/loose_features.json"
    if lf.is_file():
        lf = json.loads(lf.read_text())
        c1, c10, re1 = lf["cuts-1"], lf["cuts-0.1"], lf["cuts-1"]["rerun_pairs"]
        ra = REPO / "reports/generalisation/rigid_agreement.json"
        bold = "" if ra.is_file() else "**"
        rows.append(f"| {bold}the default pipeline{bold} {'of session 19 (' if ra.is_file() else '(session 19: '}a loosely fitted single view's camera "
                    f"by its fit and the network's feature agreement; `bash reports/generalisation/loose_features.sh`, "
                    f"`loose_features.json`; the {re1['n']} shapes it can change re-run: {_f(re1['after'])} against "
                    f"{_f(re1['before'])}) | {_f(c1['all']['after'])} | " + " | ".join(_f(c1["per_fold"][f]["after"]) for f in "012") + " |")
        rows.append(f"| the same at 10 % of the full shapes' vertices / 10 % minus 100 %, same shapes | "
                    f"{_f(c10['all']['after'])} / {lf['cuts_density']['after']:+.3f} | | | |")
        if ra.is_file():
            ra = json.loads(ra.read_text())
            c1, c10, re1 = ra["cuts-1"], ra["cuts-0.1"], ra["cuts-1"]["rerun_pairs"]
            rows.append(f"| **the default pipeline** (session 20: and the rigid fit's image where the network's features agree "
                        f"along its map; `bash reports/generalisation/rigid_agreement.sh`, `rigid_agreement.json`; the "
                        f"{re1['n']} shapes it can change re-run, {c1['placed']} placed by it: {_f(re1['after'])} against "
                        f"{_f(re1['before'])}) | {_f(c1['all']['after'])} | " + " | ".join(_f(c1["per_fold"][f]["after"]) for f in "012") + " |")
            rows.append(f"| the same at 10 % of the full shapes' vertices ({c10['placed']} placed by it) / 10 % minus 100 %, "
                        f"same shapes | {_f(c10['all']['after'])} / {ra['cuts_density']['after']:+.3f} | | | |")
    s11 = _load("reports/eval/nested/views_gated_s11.json")
    rows.insert(-1 if not isinstance(lf, dict) else -3 - 2 * isinstance(ra, dict), "| the default pipeline of session 11 (full shapes decimated to 8000 vertices for the fit; "
                f"`views_gated_s11.json`) | {_f(s11['all']['iou'])} | "
                + " | ".join(_f(s11["per_fold"][f]["iou"]) for f in "012") + " |")
    if (REPO / "reports/eval/nested/views_second_opinion_image.json").is_file():
        im = _load("reports/eval/nested/views_second_opinion_image.json")
        lines = lambda stem: {r["shape"]: r for r in map(json.loads, (REPO / f"reports/eval/nested/{stem}_per_shape.jsonl").open())}  # noqa: E731
        a, b = lines("views_second_opinion_image"), lines("views_second_opinion")
        taken = [k for k in a if a[k]["second_opinion_taken"]]
        rows += _run_rows(im, "session 17's option, not the default: step 7's taken region as the fitted partial's "
                          "image (`OUT=runs/eval/nested-gated/second-opinion-image bash reports/eval/nested/views_gated.sh "
                          f"--jobs 2 --second_opinion image`; `views_second_opinion_image.json`; {len(taken)} shapes taken: "
                          f"{_f(sum(a[k]['iou'] for k in taken) / len(taken))} against "
                          f"{_f(sum(b[k]['iou'] for k in taken) / len(taken))} with the search's region)",
                          "the same option at 10 % of the full shapes' vertices / 10 % minus 100 %, same shapes")
    art = _load("reports/eval/nested/views_articulated.json")
    rows.append("| session 12's candidate, not adopted: the piecewise-rigid refinement's image where it scores <= 0.0914 "
                f"(`views_articulated.json`; {art['placed']['articulated']} shapes placed by it) | {_f(art['all']['iou'])} | "
                + " | ".join(_f(art["per_fold"][f]["iou"]) for f in "012") + " |")
    pr = d["placed_rigid"]
    rows.append(f"| the {pr['n']} shapes placed by the rigid image: before / now / all-ones | "
                f"{_f(pr['before'])} / {_f(pr['iou'])} / {_f(pr['all_ones_iou'])} | | | |")
    rows.append(f"| shapes placed by a single view's view | {d['placed']['view']} | | | |")
    t, t12 = d.get("ten_percent"), _load("reports/eval/nested/views_gated_s12.json")["ten_percent"]
    if t:
        rows.append(f"| full shapes at 10 % of their vertices (paper Fig. 8): the default pipeline now (session 13: "
                    f"the gate's own threshold, {t['placed']['rigid']} placed by the rigid image) / session 12 "
                    f"({t12['placed']['rigid']} placed; `views_gated_s12.json`) / before session 11 | {_f(t['iou'])} / "
                    f"{_f(t12['iou'])} / {_f(t['before'])} | | | |")
        rows.append(f"| 10 % minus 100 %, same shapes: now / session 12 / before | {-t['drop_from_100_same_shapes']:+.3f} / "
                    f"{-t12['drop_from_100_same_shapes']:+.3f} / {-t['before_drop_from_100_same_shapes']:+.3f} | | | |")
    return "\n".join(rows)


def views_speed() -> str:
    """The view step timed beside the network's path (bench/results/views.json)."""
    d = _load("bench/results/views.json")
    m = d["median"]
    return "\n".join([
        f"| `{d['command']}` ({len(d['shapes'])} CUTS pairs, medians) | seconds | baseline, same run | ratio |",
        "| --- | --- | --- | --- |",
        f"| the view step (share, fit, region) | {m['view_step_s']:.2f} | the network path (shipped model, "
        f"expected-IoU mask ∪ ZoomOut) {m['network_path_s']:.2f} | {d['ratio_view_step_over_network_path']:.1f} |",
        f"| one depth-buffer render of the full shape | {m['scan_faces_s']:.3f} | before session 11 "
        f"(np.unique over pixel rows) {m['scan_faces_rows_s']:.3f} | {1 / d['ratio_scan_faces_rows_over_new']:.2f} |"])


def session12() -> str:
    """Session 12's three candidates for coarse meshes and other poses, each beside its rule."""
    vd = _load("reports/eval/nested/view_density.json")
    af = _load("reports/eval/nested/articulated_fit.json")
    va = _load("reports/eval/nested/views_articulated.json")
    vg = _load("reports/eval/nested/views_gated_s12.json")   # session 12's default, as it was read then
    nd = _load("reports/eval/nested/network_density.json")
    cap = _load("reports/eval/nested/view_cap.json")
    s11 = _load("reports/eval/nested/views_gated_s11.json")
    on, off = vd["variants"]["densify"], vd["variants"]["off"]
    ch, conf = af["chosen"], af["confirming_half"]
    real = af["confirming_per_set"]["real"]
    rows = ["| candidate (validation: training side only) | validation | rule met | test reading | default |",
            "| --- | --- | --- | --- | --- |",
            f"| fit midpoint-densified copies of meshes below 400 / 2000 vertices (`view_density.py`, {vd['n']} pairs, "
            f"both shapes at 10 %) | gate decisions as at full resolution: {on['agree_with_full_res']} vs "
            f"{off['agree_with_full_res']} plain; placed {on['placed']} vs {off['placed']} of "
            f"{vd['placed_full_res']}; wrongly placed {on['placed_not_at_full_res']} | {'yes' if vd['adopted'] else 'no'} | "
            f"CUTS at 10 %: {_f(vg['ten_percent']['iou'])}, 10 % minus 100 % "
            f"{-vg['ten_percent']['drop_from_100_same_shapes']:+.3f} | yes |",
            f"| the piecewise-rigid refinement's image where it scores <= {af['tau_articulated']:.4f} "
            f"(`articulated_fit.py`, {af['n']} fresh pairs) | confirming half {_f(conf[ch])} vs {_f(conf['current'])} "
            f"(real poses {_f(real[ch])} vs {_f(real['current'])}); clean cuts {_f(af['clean_guard'][ch])} vs "
            f"{_f(af['clean_guard']['current'])} | {'yes' if af['adopted'] else 'no'} | CUTS {_f(va['all']['iou'])} vs "
            f"session 11's default {_f(s11['all']['iou'])} | **no** (set back after the CUTS reading) |",
            f"| fit full shapes up to 12 000 vertices undecimated (was 8000; `view_cap.py`, {cap['n']} clean nested "
            f"validation cuts) | {_f(cap['caps']['12000']['iou'])} vs {_f(cap['caps']['8000']['iou'])}; view step "
            f"{cap['caps']['12000']['median_views_s']:.1f} s vs {cap['caps']['8000']['median_views_s']:.1f} s | "
            f"{'yes' if cap['adopted'] else 'no'} | CUTS {_f(vg['all']['iou'])} (the default's row above) | yes |",
            f"| resample meshes below the network's working resolution to it (`network_density.py`, {nd['n']} pairs at "
            f"10 %) | {_f(nd['all']['on_10'])} vs {_f(nd['all']['off_10'])} (rule +0.01) | "
            f"{'yes' if nd['adopted'] else 'no'} | not run | no |"]
    return "\n".join(rows)


def session13() -> str:
    """Session 13's candidates (coarse meshes, other poses), each beside its rule and test reading."""
    at = _load("reports/eval/nested/articulated_tied.json")
    ud = _load("reports/eval/nested/union_density.json")
    gd = _load("reports/eval/nested/gate_density.json")
    dp = _load("reports/eval/nested/distinct_pairs.json")
    rc = _load("reports/eval/nested/rigid_candidate.json")
    vg = _load("reports/eval/nested/views_gated.json")
    s12 = _load("reports/eval/nested/views_gated_s12.json")
    f, ps = at["fresh"], at["fresh_per_set"]
    u, uc = ud["at_10"]["all"], ud["at_10"]["clean"]
    g, gc = gd["confirming"], gd["choosing"]
    rg = dp["rigid_gate_choice"]
    now10 = {r["shape"]: r for r in _records("reports/eval/nested/views_gated_10_per_shape.jsonl")}
    then10 = {r["shape"]: r for r in _records("reports/eval/nested/views_gated_s12_10_per_shape.jsonl")}
    moved = [k for k in now10 if now10[k]["views_region"] != then10[k]["views_region"]]
    moved_now = _f(sum(now10[k]["iou"] for k in moved) / len(moved)) if moved else ""
    moved_then = _f(sum(then10[k]["iou"] for k in moved) / len(moved)) if moved else ""
    return "\n".join([
        "| candidate (validation: training side only) | validation | rule met | test reading | default |",
        "| --- | --- | --- | --- | --- |",
        f"| the view step's choices re-made on the {dp['scan_views']['n']} distinct procedural + noisy pairs "
        f"({dp['duplicates_dropped']} repeats dropped; `distinct_pairs.py`) | single view {dp['scan_views']['chosen']} "
        f"as before; densify agrees {dp['view_density']['densify']['agree_with_full_res']} vs "
        f"{dp['view_density']['off']['agree_with_full_res']}; tau's decile {rg['tau']:.4f} vs the shipped "
        f"{rg['shipped_tau']:.4f}, {_f(rg['adoption_pairs_distinct_tau']['gated'])} vs "
        f"{_f(rg['adoption_pairs_shipped_tau']['gated'])} on the adoption pairs (keep unless +0.01) | "
        f"{'yes' if dp['scan_views']['passed'] and dp['view_density']['passed'] else 'no'}; tau kept | not run | "
        "unchanged |",
        f"| the piecewise-rigid refinement only where the rigid score is <= {at['choosing']['tau_rigid']:.4f} "
        f"(`articulated_tied.py`; chosen on {at['choosing']['n']} pairs, then {f['n']} fresh) | "
        f"{_f(f['chosen'])} vs {_f(f['current'])} (real poses {_f(ps['real2']['chosen'])} vs "
        f"{_f(ps['real2']['current'])}; rule +0.02) | {'yes' if at['adopted'] else 'no'} | not run | no |",
        f"| ZoomOut's region alone on full shapes below 2000 vertices (`union_density.py`, {u['n']} pairs at 10 %) | "
        f"{_f(u['candidate'])} vs {_f(u['union'])} (clean cuts {_f(uc['candidate'])} vs {_f(uc['union'])}; rule "
        f"+0.01); the view step placed {u['placed']} at 10 % vs {ud['at_100']['all']['placed']} at 100 % | "
        f"{'yes' if ud['adopted'] else 'no'} | not run | no |",
        f"| the gate's own threshold on densified full shapes, {gd['chosen']:.4f} (`gate_density.py`; chosen on "
        f"{gc['n']} pairs at 10 %, confirmed on {g['n']} fresh) | {_f(g['chosen'])} vs {_f(g['current'])} (new clean "
        f"cuts {_f(g['clean2']['chosen'])} vs {_f(g['clean2']['current'])}, real poses {_f(g['real2']['chosen'])} vs "
        f"{_f(g['real2']['current'])}) | {'yes' if gd['adopted'] else 'no'} | CUTS at 10 %: "
        f"{_f(vg['ten_percent']['iou'])} vs session 12's {_f(s12['ten_percent']['iou'])}; the {len(moved)} shapes "
        f"placed differently: {moved_now} vs {moved_then} | yes |",
        f"| the loose rigid image as one more refined candidate of the axiomatic search (`rigid_candidate.py`, "
        f"{rc['all']['n']} pairs, no network) | {_f(rc['all']['candidate'])} vs the shipped axiomatic path "
        f"{_f(rc['all']['shipped'])} (rule +0.02) | {'yes' if rc['adopted'] else 'no'} | not run | no (not built) |"])


def session18() -> str:
    """Session 18's candidates and diagnoses (views_agreement, views_scores, views_consensus, mask_pieces, image_projection,
    soft_union, density_floor in reports/eval/nested/), each beside its trivial baselines and rule."""
    va = _load("reports/eval/nested/views_agreement.json")["sets"]
    vs = _load("reports/eval/nested/views_scores.json")["per_set"]
    vc = _load("reports/eval/nested/views_consensus.json")["choosing"]
    mp = _load("reports/eval/nested/mask_pieces.json")
    ip = _load("reports/eval/nested/image_projection.json")
    df = _load("reports/eval/nested/density_floor.json")
    yes = lambda d: "yes" if d.get("adopted") else "no"  # noqa: E731
    p11, hu, lo = va["procedural11"], va["humans"], va["loso"]
    c10, c100 = ip["choosing"]["10"], ip["choosing"]["100"]
    cl10, cl100 = ip["per_set"]["clean"]["10"], ip["per_set"]["clean"]["100"]
    rows = ["| candidate or diagnosis (script; rule in its docstring, written before its run) | pairs | candidate | "
            "today's | all-ones / random region | adopted |", "| --- | --- | --- | --- | --- | --- |",
            f"| a loose single-view fit's camera chosen by agreement with the network's region (`views_agreement.py`; "
            f"rule: +0.03 on procedural11) | procedural11, placed by the view ({p11['view_placed']}) | best: fit + agreement "
            f"rank sum {_f(p11['fit+agree'])}; agreement {_f(p11['agree_region'])}; the network's region {_f(p11['net'])} | "
            f"fit {_f(p11['fit'])} (best of 20: {_f(p11['best'])}) | {_baselines(p11)} | {yes(_load('reports/eval/nested/views_agreement.json').get('confirm', {}))} |",
            f"| the same, TOSCA humans (a veto set: the network trained on them) | {hu['view_placed']} | soft agreement "
            f"{_f(hu['agree_prob'])}; the network's region {_f(hu['net'])} | fit {_f(hu['fit'])} (best {_f(hu['best'])}) | "
            f"{_baselines(hu)} | |",
            f"| the same, leave-one-subject-out test scans and mixtures (a test reading, after the verdict) | "
            f"{lo['view_placed']} | rank sum {_f(lo['fit+agree'])}; soft agreement {_f(lo['agree_prob'])} | fit "
            f"{_f(lo['fit'])} (best {_f(lo['best'])}) | {_baselines(lo)} | |",
            f"| the same hypotheses scored after a piecewise-rigid fit (`views_scores.py`, a diagnosis; 0.05 would have "
            f"earned a rule) | humans {vs['humans']['n']}; procedural {vs['procedural11']['n'] + vs.get('procedural12', {'n': 0})['n']} | "
            f"humans: 2-32 patches {_f(vs['humans']['art'])}, 2-4 patches {_f(vs['humans']['art4'])}, untrimmed "
            f"{_f(vs['humans']['untrimmed'])}; procedural11: {_f(vs['procedural11']['art'])} | fit "
            f"{_f(vs['humans']['fit'])}; {_f(vs['procedural11']['fit'])} | {_baselines(hu)}; {_baselines(p11)} | — |",
            "| the same hypotheses voting: the medoid of their regions (`views_consensus.py`; rule: +0.03 on the "
            f"choosing pairs) | humans, procedural11, procedural12 ({vc['n']}) | medoid of 5 {_f(vc['consensus5'])}, "
            f"of 20 {_f(vc['consensus20'])} | fit {_f(vc['fit'])} (best {_f(vc['best'])}) | {_baselines(vc)} | "
            f"{yes(_load('reports/eval/nested/views_consensus.json'))} |",
            f"| the final region's stray pieces dropped (`mask_pieces.py`; rule: +0.01 on both groups) | choosing "
            f"{mp['choosing']['n']}; confirming {mp['confirming']['n']} | largest piece {_f(mp['choosing']['largest'])}; "
            f"{_f(mp['confirming']['largest'])} | {_f(mp['choosing']['default'])}; {_f(mp['confirming']['default'])} | "
            f"{_baselines(mp['choosing'])}; {_baselines(mp['confirming'])} | {yes(mp)} |",
            f"| the fitted partial's image laid on the surface, not snapped to vertices (`image_projection.py`; rule: "
            f"+0.005 at 10 %) | placed choosing pairs at 10 % ({c10['placed']}) / full resolution ({c100['placed']}) | "
            f"one-ring projection {_f(c10['ring'])} / {_f(c100['ring'])}; unsnapped {_f(c10['moved'])} / {_f(c100['moved'])} | "
            f"{_f(c10['snap'])} / {_f(c100['snap'])} | {_baselines(c10)}; {_baselines(c100)} | {yes(ip)} |",
            f"| the same, clean same-pose cuts only | {cl10['placed']} / {cl100['placed']} | {_f(cl10['ring'])} / "
            f"{_f(cl100['ring'])} | {_f(cl10['snap'])} / {_f(cl100['snap'])} | {_baselines(cl10)}; {_baselines(cl100)} | |"]
    su = _load("reports/eval/nested/soft_union.json")
    sc, sn = su["choosing"], su["choosing"]["on_network_path"]
    rows.append(f"| the network path's region as one expected-IoU cut of the averaged opinions, (p + z) / 2, instead "
                f"of the union (`soft_union.py`; rule: +0.01 on both groups) | choosing {sc['n']} (network path "
                f"{sc['network_path']}) | {_f(sc['soft'])} (network path {_f(sn['soft'])}, area {_f(sn['area_soft'])}); "
                f"threshold mask ∪ ZoomOut {_f(sc['threshold_union'])} | {_f(sc['union'])} (network path {_f(sn['union'])}, "
                f"area {_f(sn['area_union'])}; truth {_f(sn['gt_area'])}) | {_baselines(sc)} | {yes(su)} |")
    for key, label in (("clean", "clean validation cuts"), ("cuts", "CUTS (a test reading)")):
        d = df.get(key)
        if d:
            rows.append(f"| where the 10 % drop is (`density_floor.py`, a diagnosis): full resolution / its region carried "
                        f"to 10 % by the ground truth's rule / the pipeline at 10 % | {label} ({d['n']}) | "
                        f"{_f(d['full'])} / {_f(d['transferred'])} / {_f(d['coarse'])} (metric's share "
                        f"{d['metric_share']:+.3f}, pipeline's {d['pipeline_share']:+.3f}) | | "
                        f"{_f(d.get('all_ones_full'))} / {_f(d.get('random_region_full'))} (full); "
                        f"{_f(d.get('all_ones_coarse'))} / {_f(d.get('random_region_coarse'))} (10 %) | — |")
    return "\n".join(rows)


def session21() -> str:
    """Session 21: ZoomOut's initial map from geodesically consistent anchors against the features' nearest
    neighbours (zoomout_anchors.json), on the network-path pairs of six fresh validation sets, beside baselines."""
    z = _load("reports/eval/nested/zoomout_anchors.json")
    p, ci, bars = z["pooled"], z["pooled_gain_90ci"], z["rule_bars"]
    rows = ["| ZoomOut's initial map (script; rule in its docstring, written before its run) | pairs | anchors | "
            "features (the default) | all-ones / random region | adopted |", "| --- | --- | --- | --- | --- | --- |",
            f"| geodesically consistent feature matches (`zoomout_anchors.py`; rule: pooled gain >= {bars['gain']}, each "
            f"kind of set >= -{bars['loss_per_kind_of_set']}) | network-path pairs of procedural33-34, real33-34, "
            f"clean33-34: {p['n']} of {z['n']} ({p['better_by_0.01']} better, {p['worse_by_0.01']} worse by 0.01) | "
            f"{_f(p['anchors'])} (gain 90 % bootstrap {ci[0]:+.3f} to {ci[1]:+.3f}) | {_f(p['features'])} | {_baselines(p)} | "
            f"{'yes' if z.get('adopted') else 'no'} |"]
    for group in ("per_kind_of_set", "per_partiality"):
        for k, b in z[group].items():
            label = f"{k} sets" if group == "per_kind_of_set" else k
            rows.append(f"| the same, {label} | {b['n']} | {_f(b['anchors'])} | {_f(b['features'])} | {_baselines(b)} | |")
    a = z["all_pairs"]
    rows.append(f"| the default pipeline over all pairs of the six sets (the view step places the others) | {z['n']} | "
                f"{_f(a['anchors'])} | {_f(a['features'])} | {_baselines(a)} | |")
    return "\n".join(rows)


def session21_fit() -> str:
    """Session 21: ZoomOut started from the rigid fit's map (zoomout_from_fit.json), on the choosing pairs."""
    z = _load("reports/eval/nested/zoomout_from_fit.json")
    labels = {"view": ("single views placed by their loose fit", {"zo_fit": "ZoomOut from the fit",
                                                                  "zo_fit_view": "that and the view in common"}),
              "network": ("pairs left to the network path", {"zo_fit": "ZoomOut from the best rigid fit",
                                                             "union_fit": "the network's mask united with it"})}
    rows = [f"| pairs (`zoomout_from_fit.py`, choosing sets procedural39 / real39; rule: best +{z['rule_bars']['gain']} "
            "there, then confirmed) | n | today's region | variants | all-ones / random region | candidate |",
            "| --- | --- | --- | --- | --- | --- |"]
    for g, (label, names) in labels.items():
        r = z["groups"][g]
        ch, today = r["choosing"], g  # the group is named by its region today
        rows.append(f"| {label} | {ch['n']} | {_f(ch[today])} | "
                    + "; ".join(f"{n} {_f(ch[k])}" for k, n in names.items())
                    + f" | {_baselines(ch)} | {r.get('candidate') or 'none'} |")
    return "\n".join(rows)


def after_zoomout() -> str:
    """Session 23: the dual refinement after ZoomOut behind its cost safeguard (dual_after_zoomout_fresh.json): the
    validation that chose it and the test readings, each beside the network, ZoomOut and the trivial baselines."""
    d = _load("reports/eval/nested/dual_after_zoomout_fresh.json")
    pick, per = d.get("pick", "zo_dual_fine_safeguard"), d["per_set"]
    rows = ["| pairs (`dual_after_zoomout_fresh.py`; rule: the better variant >= ZoomOut + 0.01 on the 48 validation "
            "pairs, better by 0.01 on more pairs than worse) | n | network (threshold) | + ZoomOut | + ZoomOut + dual, k 20, "
            "safeguarded | **+ ZoomOut + dual, k 40 on 4000 vertices, safeguarded** | the same unguarded | better / worse "
            "than ZoomOut by 0.01 (k 40) | all-ones / random region |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    fine, plain = "zo_dual_fine_safeguard", "zo_dual_safeguard"
    blocks = [("validation: nested validation cuts, index 2-3 (nested fold-0 checkpoint)", per.get("nested23")),
              ("validation: fresh engine cuts of the null shapes, seed 8200", per.get("clean42")),
              ("validation, both (chooses)", d["validation"]),
              ("SHREC'16 CUTS, 120 shapes, each fold's nested checkpoint (a test reading)", per.get("cuts")),
              ("leave-one-subject-out protocol, each subject's committed model (a test reading)", per.get("loso"))]
    blocks += [(f"CUTS fold {f}", b) for f, b in (d.get("cuts_per_fold") or {}).items()]
    blocks += [(f"leave-one-subject-out, kind {k}", b) for k, b in (d.get("loso_per_kind") or {}).items()]
    for label, b in blocks:
        if b:
            rows.append(f"| {label} | {b['n']} | {_f(b['network'])} | {_f(b['zoomout'])} | {_f(b[plain])} | {_f(b[fine])} | "
                        f"{_f(b[fine + '_unguarded'])} | {b[fine + '_better_by_0.01']} / {b[fine + '_worse_by_0.01']} | "
                        f"{_baselines(b)} |")
    bp = REPO / "bench/results/zoomout_dual.json"
    if bp.is_file():
        b = json.loads(bp.read_text())
        m = b["median"]
        rows.append(f"| seconds a CUTS pair (`{b['command']}`: {len(b['shapes'])} fold-0 shapes, one thread, the three in "
                    f"one run; medians, ratio to ZoomOut) | {len(b['rows'])} runs | | {m['zoomout_s']:.1f} s | "
                    f"{m['zoomout_dual_k20_s']:.1f} s ({b['ratio_zoomout_dual_k20_over_zoomout']:.1f}x) | "
                    f"{m['zoomout_dual_s']:.1f} s ({b['ratio_zoomout_dual_over_zoomout']:.1f}x) | | | |")
    rows.append(f"| verdict of the validation rule: {pick} | | | | | passed: {'yes' if d.get('passed') else 'no'} | | | |")
    return "\n".join(rows)


def session24_probe() -> str:
    """Session 24: the over-fitting probe (overfit_probe.json): 8 engine pairs, their own and other draws."""
    o = _load("reports/generalisation/overfit_probe.json")
    rows = ["| over-fitting probe (`overfit_probe.py`: the engine recipe on 8 engine pairs of cat and wolf, 40 epochs) | "
            "pairs | last epoch's weights | best-validation epoch's weights (the exported checkpoint) | all-ones |",
            "| --- | --- | --- | --- | --- |"]
    for role, label in (("train", "its own 8 training pairs"), ("validation", "other draws of the same subjects")):
        b = o[role]
        rows.append(f"| {label} | {b['n']} | {_f(b['last_epoch'])} | {_f(b['best_validation_epoch'])} "
                    f"(epoch {o['best_validation_epoch']}) | {_f(b['all_ones'])} |")
    return "\n".join(rows)


def descriptor_si() -> str:
    """Session 26: the SI-LBO's heat kernel signature as the network's input (descriptor_si.json)."""
    d = _load("reports/generalisation/descriptor_si.json")
    sets = d["sets"]
    rows = [f"| descriptor (each shape's channels standardised on their own) | procedural subjects ({sets['synthetic']['n']} pairs): "
            f"mean distance | within {d['radius']} | real subjects' TOSCA poses ({sets['engine']['n']} pairs): mean distance | "
            f"within {d['radius']} | chosen |", "| --- | --- | --- | --- | --- | --- |"]
    for k in (k for k in sets["synthetic"] if k != "n"):
        a, b = sets["synthetic"][k], sets["engine"][k]
        rows.append(f"| {k} | {_f(a['mean_distance'])} | {_f(a['within'])} | {_f(b['mean_distance'])} | {_f(b['within'])} | "
                    f"{'yes' if d['chosen'] == k else ''} |")
    return "\n".join(rows)


def session26_ship() -> str:
    """Session 26: the shipped model against a candidate trained with the eighth recipe on all eight subjects,
    by session 5's rule (validation_v3.json: validate.py --v2, both in today's pipeline)."""
    d = _load("reports/generalisation/validation_v3.json")["models"]
    sets = (("synthetic", "procedural subjects"), ("engine", "real subjects' TOSCA poses"), ("null", "SHREC'16 null shapes"))
    rows = ["| model | " + " | ".join(f"{t}: default pipeline (network alone)" for _, t in sets) + " | rank (mean of the pipeline columns) |",
            "| --- |" + " --- |" * (len(sets) + 1)]
    for name, m in d.items():
        rank = sum(m[k]["pipeline_iou"] for k, _ in sets) / len(sets)
        rows.append(f"| {name} | " + " | ".join(f"{_f(m[k]['pipeline_iou'])} ({_f(m[k]['iou'])})" for k, _ in sets)
                    + f" | {_f(rank)} |")
    m = next(iter(d.values()))
    rows.append("| all-ones / random region | " + " | ".join(f"{_f(m[k]['all_ones_iou'])} / {_f(m[k]['random_region_iou'])}"
                                                         for k, _ in sets) + " | |")
    rows.append("| pairs | " + " | ".join(str(m[k]["n"]) for k, _ in sets) + " | |")
    return "\n".join(rows)


def session26() -> str:
    """Session 26: the twelfth recipe's training-side validation (recipe_v12.json: warped training draws)."""
    return _recipe_table(26, ("v8", "eighth recipe", "loso_v8_committed.json"),
                         ("v12", "twelfth recipe (every draw warped, data.sources.warp 0.3)", "loso_v12_committed.json"))


def session26_dropout() -> str:
    """Session 26: the thirteenth recipe's training-side validation (recipe_v13.json: dropout 0.5)."""
    return _recipe_table(26, ("v8", "eighth recipe (no dropout)", "loso_v8_committed.json"),
                         ("v13", "thirteenth recipe (dropout 0.5)", "loso_v13_committed.json"))


def session26_dependence() -> str:
    """Session 26: does the network's mask depend on its partial (partial_dependence_probe.json)?"""
    d = _load("reports/generalisation/partial_dependence_probe.json")
    rows = ["| 8 partials against one full shape (`partial_dependence_probe.py`; eighth recipe's models) | full shapes | "
            "prediction against its own partial's truth | against the other partials' truths | specificity (own - others) | "
            "the truths' own specificity | predicted regions alike (pairwise IoU) | true regions alike | all-ones |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for role, label in (("unseen", "unseen procedural subjects 63-64"), ("seen", "the model's own training subjects (TOSCA)")):
        for s, b in [*d[role]["per_set"].items(), ("pooled", d[role]["pooled"])]:
            who = f"{s} held out" if s != "pooled" else "both models"
            rows.append(f"| {label}, {who} | {b['n_shapes']} | {_f(b['own'])} | {_f(b['others'])} | {_f(b['specificity'])} | "
                        f"{_f(b['truth_specificity'])} | {_f(b['predicted_alike'])} | {_f(b['truth_alike'])} | {_f(b['all_ones'])} |")
    return "\n".join(rows)


def session26_subjects() -> str:
    """Session 26: the partial-dependence margin with 36 procedural training subjects (subjects_probe.json)."""
    d = _load("reports/generalisation/subjects_probe.json")
    names = {"v8": "eighth recipe, cat held out", "v8_procedural36": "the same + 36 procedural training subjects (seeds 65-70)"}
    rows = ["| model (8 partials against each of 12 unseen procedural shapes, subjects 63-64) | prediction against its own "
            "partial's truth | against the other partials' truths | specificity (own - others; reading: >= 0.10) | "
            "predicted regions alike | true regions alike | all-ones |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for m, b in d["models"].items():
        rows.append(f"| {names.get(m, m)} | {_f(b['own'])} | {_f(b['others'])} | {_f(b['specificity'])} | "
                    f"{_f(b['predicted_alike'])} | {_f(b['truth_alike'])} | {_f(b['all_ones'])} |")
    rows.append(f"| margin reached | | | {'yes' if d['margin_reached'] else 'no'} | | | |")
    return "\n".join(rows)


def session26_probe() -> str:
    """Session 26: does the network's matching know the region better than its mask head? (pushforward_probe.json)"""
    o = _load("reports/generalisation/pushforward_probe.json")
    rows = ["| pushforward probe (`pushforward_probe.py`; eighth recipe's models; fresh procedural subjects 57-58) | pairs | "
            "mask head (threshold 0.5) | partial's area pushed through the soft feature map | through the nearest-neighbour map | "
            "all-ones / random region |",
            "| --- | --- | --- | --- | --- | --- |"]
    blocks = [(f"{s} held out", b) for s, b in o["per_set"].items()] + [(f"kind {k}", b) for k, b in o["per_kind"].items()]
    for label, b in blocks + [("pooled", o["pooled"])]:
        rows.append(f"| {label} | {b['n']} | {_f(b['network'])} | {_f(b['push'])} | {_f(b['push_nn'])} | {_baselines(b)} |")
    return "\n".join(rows)


def session24() -> str:
    """Session 24: the over-fitting probe (overfit_probe.json), the eighth recipe's training-side validation
    (recipe_v8.json) and, once every subject's model is in, the protocol read with it (loso_v8_committed.json)
    beside the fifth recipe's committed reading (loso_committed.json)."""
    return _recipe_table(24, ("v5", "fifth recipe (24 draws a subject, 12 epochs)", "loso_committed.json"),
                         ("v8", "eighth recipe (72 draws, 5 epochs)", "loso_v8_committed.json"))


def session25() -> str:
    """Session 25: the ninth recipe's training-side validation (recipe_v9.json: new engine draws every epoch)
    and, once every subject's model is in, the protocol read with it (loso_v9_committed.json) beside the
    eighth recipe's (loso_v8_committed.json)."""
    return _recipe_table(25, ("v8", "eighth recipe (72 draws a subject, seen in each of 5 epochs)", "loso_v8_committed.json"),
                         ("v9", "ninth recipe (72 new draws every epoch, 360 in all)", "loso_v9_committed.json"))


def session25_lr() -> str:
    """Session 25: the tenth recipe's training-side validation (recipe_v10.json: three times the learning rate)."""
    return _recipe_table(25, ("v8", "eighth recipe (lr 1e-3)", "loso_v8_committed.json"),
                         ("v10", "tenth recipe (lr 3e-3)", "loso_v10_committed.json"))


def session25_long() -> str:
    """Session 25: the eleventh recipe's training-side validation (recipe_v11.json: twice the budget)."""
    return _recipe_table(25, ("v8", "eighth recipe (5 epochs, 72 draws a subject)", "loso_v8_committed.json"),
                         ("v11", "eleventh recipe (10 epochs, 360 draws each seen twice)", "loso_v11_committed.json"))


def _recipe_table(session: int, old: tuple, new: tuple) -> str:
    """A recipe's validation (``recipe_<new>.json``) and protocol reading against the committed recipe's;
    ``old`` / ``new``: (recipe key, column title, protocol JSON under reports/generalisation)."""
    (o, o_title, o_json), (n, n_title, n_json) = old, new
    v = _load(f"reports/generalisation/recipe_{n}.json")
    rows = [f"| what (session {session}) | pairs | {o_title} | {n_title} | all-ones / random region |",
            "| --- | --- | --- | --- | --- |"]
    for s, b in v["per_set"].items():
        val = v["best_validation"][s]
        rows.append(f"| validation, {s} held out: fresh procedural pairs, network alone (expected-IoU mask) | {b['n']} | "
                    f"{_f(b[o])} ({_f(b[f'{o}_expected_iou'])}) | {_f(b[n])} ({_f(b[f'{n}_expected_iou'])}) | {_baselines(b)} |")
        rows.append(f"| validation, {s} held out: best IoU on its training subjects' validation draws | | {_f(val[o])} | "
                    f"{_f(val.get(n))} | |")
    b = v["pooled"]
    rows.append(f"| validation pooled (rule: procedural +0.02, validation draws >= -0.01) | {b['n']} | {_f(b[o])} | "
                f"{_f(b[n])} | {_baselines(b)} |")
    rows.append(f"| verdict | | | passed: {'yes' if v.get('passed') else 'no'} | |")
    path = REPO / "reports" / "generalisation" / n_json
    if path.is_file():
        new_r, old_r = json.loads(path.read_text()), _load(f"reports/generalisation/{o_json}")
        blocks = [("all", "all")] + [(f"held-out {k}", ("per_subject", k)) for k in new_r["per_subject"]] \
            + [(f"kind {k}", ("per_kind", k)) for k in new_r["per_kind"]]
        names = {"default": "default pipeline", "network": "network alone", "dual": "network + dual",
                 "zoomout": "network + ZoomOut"}
        for label, key in blocks:
            a, c = (d["all"] if key == "all" else d[key[0]][key[1]] for d in (old_r, new_r))
            for what, name in list(names.items())[: 4 if key == "all" else 2]:
                rows.append(f"| protocol (test reading), {label}: {name} | {c['n']} | {_f(a[what])} | {_f(c[what])} | "
                            f"{_baselines(c)} |")
    return "\n".join(rows)


def session23() -> str:
    """Session 23: a loose single view's camera by the dual Dirichlet spectra of each hypothesis' region
    (views_spectra.json), on fresh validation pairs and, after the verdict, the protocol's loose views."""
    v = _load("reports/eval/nested/views_spectra.json")
    base, bars = v["rule_bars"]["base"], v["rule_bars"]
    groups = [("choosing: procedural42-44", v["choosing"]), ("confirming: procedural45-47", v["confirming"]),
              ("TOSCA human scans, humans3 (a veto set: the shipped model trained on these subjects)", v["per_set"]["humans3"])]
    if "loso" in v["per_set"]:
        groups.append(("leave-one-subject-out test scans and mixtures (a test reading, after the verdict)", v["per_set"]["loso"]))
    rows = [f"| loose single views (`views_spectra.py`; rule: the best candidate +{bars['choosing_gain']} over {base} choosing, "
            f"+{bars['confirming_gain']} confirming, humans3 >= -{bars['humans3_loss']}) | pairs | fit + features (today's) | "
            "+ LBO and SI spectra | + LBO spectra | + SI spectra | spectra alone | fit alone | best of 20 | all-ones / random region |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for label, b in groups:
        rows.append(f"| {label} | {b['n']} | {_f(b[base])} | {_f(b['fit+cos+spec'])} | {_f(b['fit+cos+lbo'])} | "
                    f"{_f(b['fit+cos+si'])} | {_f(b['spec'])} | {_f(b['fit'])} | {_f(b['best'])} | {_baselines(b)} |")
    rows.append(f"| verdict: the choosing pick {v['pick']} | | adopted: {'yes' if v['adopted'] else 'no'} | | | | | | | |")
    return "\n".join(rows)


def session22_loso() -> str:
    """Sessions 21-22: the leave-one-subject-out protocol with the committed models (loso_committed.json): the
    default pipeline, the network alone and refined by the dual alignment or ZoomOut, beside session 20's records
    and the trivial baselines."""
    z = _load("reports/generalisation/loso_committed.json")
    rows = ["| pairs (`loso_committed.sh`; committed models `checkpoints/loso_v5/`) | n | default pipeline | network alone | "
            "network + dual | network + ZoomOut | default, session 20's records | pairs within 0.001 of them | "
            "all-ones / random region |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    blocks = [("all", z["all"])] + [(f"held-out {k}", b) for k, b in z["per_subject"].items()] \
        + [(f"kind {k}", b) for k, b in z["per_kind"].items()]
    for label, b in blocks:
        rows.append(f"| {label} | {b['n']} | {_f(b['default'])} | {_f(b['network'])} | {_f(b['dual'])} | {_f(b['zoomout'])} | "
                    f"{_f(b['session20_default'])} | "
                    f"{b['same_as_session20']} | {_baselines(b)} |")
    return "\n".join(rows)


def session21_views() -> str:
    """Session 21: which region a loosely fitted single view gives (view_region_variants.json), beside baselines."""
    v = _load("reports/eval/nested/view_region_variants.json")
    names = {"image": "the fitted partial's image", "union": "view or image", "inter": "view and image",
             "dilate1": "view grown by a ring", "dilate2": "by two rings", "erode1": "view shrunk by a ring",
             "cone_any": "seen from any of 7 cameras within 10 degrees", "cone_all": "from all 7"}
    ch, co = v["choosing"], v.get("confirming", {})
    rows = ["| region of a single view placed by its loose fit (`view_region_variants.py`; rule: best on choosing "
            f"+{v['rule_bars']['gain']}, then +{v['rule_bars']['gain']} confirming, each kind >= -{v['rule_bars']['loss_per_kind']}) | "
            f"choosing ({ch['n']} pairs) | confirming ({co.get('n', 0)} pairs) | adopted |", "| --- | --- | --- | --- |",
            f"| the fitted camera's view (today's) | {_f(ch['view'])} | {_f(co.get('view'))} | |"]
    for k, label in names.items():
        cand = k == v.get("candidate")
        rows.append(f"| {label}{' (the candidate)' if cand else ''} | {_f(ch[k])} | {_f(co.get(k))} | "
                    f"{('yes' if v.get('adopted') else 'no') if cand else ''} |")
    rows.append(f"| all-ones / random region | {_baselines(ch)} | {_baselines(co)} | |")
    return "\n".join(rows)


def session20() -> str:
    """Session 20: the rigid image by feature agreement confirmed on fresh real poses (rigid_gate_real.json) and
    its test readings as the default (rigid_agreement.json, the synthetic benchmark, the demo), beside baselines."""
    g = _load("reports/eval/nested/rigid_gate_real.json")
    p, ci = g["pooled"], g["pooled_gain_90ci"]
    rows = ["| candidate or test reading (script; rule in its docstring, written before its run) | pairs | with it | "
            "without (session 19's default) | all-ones / random region | adopted |", "| --- | --- | --- | --- | --- | --- |",
            f"| the rigid fit's image where the network's features agree along its map (cosine >= {g['tau']:.3f}, session "
            f"19's), fresh real TOSCA poses (`rigid_gate_real.py`; rule: pooled gain >= {g['rule_bar']['pooled gain']}) | "
            f"network-path pairs of real13-16, {p['n']} ({p['taken']} taken) | {_f(p['gate'])} (gain 90 % bootstrap "
            f"{ci[0]:+.3f} to {ci[1]:+.3f}) | {_f(p['default'])} | {_baselines(p)} | {'yes' if g.get('adopted') else 'no'} |"]
    for k, b in g["per_kind"].items():
        rows.append(f"| the same, {k} | {b['n']} ({b['taken']} taken) | {_f(b['gate'])} | {_f(b['default'])} | {_baselines(b)} | |")
    rp = REPO / "reports/generalisation/rigid_agreement.json"
    if rp.is_file():
        r = json.loads(rp.read_text())
        for key, label in (("loso", "leave-one-subject-out protocol, each subject's own model"),
                           ("cuts-1", "SHREC'16 CUTS, nested checkpoints"), ("cuts-0.1", "the same at 10 % of the vertices")):
            a, re_ = r[key]["all"], r[key]["rerun_pairs"]
            rows.append(f"| the default pipeline with it, {label} (`rigid_agreement.sh`; a test reading; {re_['n']} "
                        f"network-path pairs re-run, {r[key]['placed']} placed by it) | {a['n']} | {_f(a['after'])} | "
                        f"{_f(a['before'])} | {_f(a['all_ones'])} / {_f(a['random_region'])} | |")
    sp = REPO / "reports/generalisation/synthetic_rigid_agreement/summary.json"
    if sp.is_file():
        m = json.loads(sp.read_text())["settings"]["rigid_agreement"]["mean"]
        old = _load("reports/generalisation/synthetic_second_opinion/summary.json")["settings"]["second_opinion"]["mean"]
        rows.append(f"| the default pipeline with it, the synthetic benchmark (`ONLY_NEW=2 bash reports/generalisation/"
                    f"synthetic.sh`; a test reading) | {m['n']} | {_f(m['iou'])} | {_f(old['iou'])} | "
                    f"{_f(m['all_ones_iou'])} / {_f(m['random_region_iou'])} | |")
    fp = REPO / "reports/eval/nested/views_fallback.json"
    if fp.is_file():
        v = json.loads(fp.read_text())
        if "confirming" in v:
            c, f, h = v["choosing"], v["confirming"], v["humans2"]
            rows.append(f"| a loose single view only where its chosen camera's feature agreement is at least tau "
                        f"({v['tau']:.3f}, chosen on the choosing pairs), else the network path (`views_fallback.py`; rule: "
                        f"+{v['rule_bars']['confirming gain']} confirming, humans2 >= -{v['rule_bars']['humans2 loss']}) | "
                        f"session 19's loose views, choosing {c['n']} ({c['fell_back']} fall back) / confirming {f['n']} "
                        f"({f['fell_back']}) / humans2 {h['n']} ({h['fell_back']}) | {_f(c['fallback'])} / {_f(f['fallback'])} / "
                        f"{_f(h['fallback'])} (network path {_f(c['network'])} / {_f(f['network'])} / {_f(h['network'])}) | "
                        f"view {_f(c['view'])} / {_f(f['view'])} / {_f(h['view'])} | {_baselines(c)}; {_baselines(f)}; {_baselines(h)} | "
                        f"{'yes' if v.get('adopted') else 'no'} |")
        if "loso" in v:
            lo = v["loso"]
            rows.append(f"| the same, leave-one-subject-out loose views (a test reading, after the verdict) | {lo['n']} "
                        f"({lo['fell_back']} fall back) | {_f(lo['fallback'])} (network path {_f(lo['network'])}) | view "
                        f"{_f(lo['view'])} | {_baselines(lo)} | |")
    bp = REPO / "bench/results/rigid_agreement.json"
    if bp.is_file():
        b = json.loads(bp.read_text())
        med, placed = b["median"], sum(r["agreement_placed"] == "rigid_features" for r in b["rows"])
        rows.append(f"| seconds a CUTS pair the view step does not place by its fit alone, with it against without (`{b['command']}`, "
                    f"{len(b['shapes'])} pairs, {placed} of {len(b['rows'])} runs placed by it, one thread, same run; medians) | "
                    f"{len(b['rows'])} runs | {med['agreement_s']:.1f} s (view step {med['agreement_views_s']:.1f} s) | "
                    f"{med['without_s']:.1f} s (view step {med['without_views_s']:.1f} s; ratio "
                    f"{b['ratio_agreement_over_without']:.2f}) | | — |")
    return "\n".join(rows)


def session19() -> str:
    """Session 19's candidates (views_features, zoomout_variants, nicp_look in reports/eval/nested/) and the test
    readings of the adopted one (reports/generalisation/loose_features.json), each beside its trivial baselines."""
    vf = _load("reports/eval/nested/views_features.json")
    lf = _load("reports/generalisation/loose_features.json")
    nl = _load("reports/eval/nested/nicp_look.json")
    yes = lambda d: "yes" if d.get("adopted") else "no"  # noqa: E731
    c, f, h, lo = vf["choosing"], vf["confirming"], vf["per_set"]["humans2"], vf["per_set"]["loso"]
    rows = ["| candidate, look or test reading (script; rule in its docstring, written before its run) | pairs | candidate | "
            "today's | all-ones / random region | adopted |", "| --- | --- | --- | --- | --- | --- |",
            f"| a loosely fitted single view's camera by the rank sum of its fit score and the network's feature agreement "
            f"along its map (`views_features.py`; rule: +0.03 choosing, +0.02 confirming, humans2 >= -0.01) | choosing: "
            f"procedural21-23, placed by a loose view ({c['n']}) | {_f(c['fit+cos'])} (features alone {_f(c['cos'])}; "
            f"median-distance rank sum {_f(c['fit+dmed'])}) | fit {_f(c['fit'])} (best of 20: {_f(c['best'])}) | {_baselines(c)} | "
            f"{yes(vf)} |",
            f"| the same, confirming: procedural24-26 | {f['n']} | {_f(f['fit+cos'])} | fit {_f(f['fit'])} (best "
            f"{_f(f['best'])}) | {_baselines(f)} | |",
            f"| the same, TOSCA human scans (a veto set: the shipped network trained on these subjects) | {h['n']} | "
            f"{_f(h['fit+cos'])} | fit {_f(h['fit'])} (best {_f(h['best'])}) | {_baselines(h)} | |",
            f"| the same, leave-one-subject-out test scans and mixtures (a test reading, after the verdict) | {lo['n']} | "
            f"{_f(lo['fit+cos'])} | fit {_f(lo['fit'])} (best {_f(lo['best'])}) | {_baselines(lo)} | |",
            f"| the default pipeline with it, all {lf['loso']['all']['n']} leave-one-subject-out pairs (`loose_features.sh`; "
            f"a test reading) | {lf['loso']['all']['n']} | {_f(lf['loso']['all']['after'])} | {_f(lf['loso']['all']['before'])} | "
            f"{_baselines(lf['loso']['all'])} | |",
            f"| the same, SHREC'16 CUTS (nested checkpoints; {lf['cuts-1']['rerun_pairs']['n']} shapes placed by a loose "
            f"view) / at 10 % of the vertices | {lf['cuts-1']['all']['n']} | {_f(lf['cuts-1']['all']['after'])} / "
            f"{_f(lf['cuts-0.1']['all']['after'])} | {_f(lf['cuts-1']['all']['before'])} / {_f(lf['cuts-0.1']['all']['before'])} | "
            f"{_baselines(lf['cuts-1']['all'])} | |"]
    zp = REPO / "reports/eval/nested/zoomout_variants.json"
    if zp.is_file():
        z = json.loads(zp.read_text())
        if "pick" in z:
            zc, zf, pick = z["groups"]["choosing"], z["groups"]["confirming"], z["pick"]
            rows.append(f"| ZoomOut's settings or basis in the network path's union (`zoomout_variants.py`; rule: +0.01 on "
                        f"both groups, each set >= -0.005) | network-path pairs, choosing {zc['n']} / confirming {zf['n']} | "
                        f"best on choosing, `{pick}`: {_f(zc[pick])} / {_f(zf[pick])}; SI basis {_f(zc['si'])} / "
                        f"{_f(zf['si'])}; dual basis {_f(zc['dual'])} / {_f(zf['dual'])} | {_f(zc['lbo'])} / {_f(zf['lbo'])} | "
                        f"{_baselines(zc)}; {_baselines(zf)} | {yes(z)} |")
    gp = REPO / "reports/eval/nested/rigid_features_gate.json"
    if gp.is_file():
        g = json.loads(gp.read_text())
        if "confirming" in g:
            gc, gf, ps = g["choosing"], g["confirming"], g["per_set"]
            worst = min((s for s in ps if s in ("procedural30", "real12", "clean13")), key=lambda s: ps[s]["gate"] - ps[s]["default"])
            rows.append(f"| the rigid fit's image where the network's features agree along its map (cosine >= "
                        f"{g['tau']:.3f}, chosen on the choosing pairs), not only where the fit is tight "
                        f"(`rigid_features_gate.py`; rule: +0.01 confirming, each set >= -0.005) | network-path pairs, "
                        f"choosing {gc['n']} ({gc['taken']} taken) / confirming {gf['n']} ({gf['taken']} taken) | "
                        f"{_f(gc['gate'])} / {_f(gf['gate'])} (worst set, {worst}: {ps[worst]['gate'] - ps[worst]['default']:+.4f}) | "
                        f"{_f(gc['default'])} / {_f(gf['default'])} | {_baselines(gc)}; {_baselines(gf)} | {yes(g)} |")
        if "loso" in g:
            ln, lp = g["loso"]["network_path"], g["loso"]["protocol"]
            rows.append(f"| the same gate, leave-one-subject-out pairs left to the network path (a test reading, after the "
                        f"verdict) / the whole protocol | {ln['n']} ({ln['taken']} taken) / {lp['n']} | {_f(ln['gate'])} / "
                        f"{_f(lp['gate'])} | {_f(ln['default'])} / {_f(lp['default'])} | {_baselines(ln)} | |")
    bp = REPO / "bench/results/loose_views.json"
    if bp.is_file():
        b = json.loads(bp.read_text())
        rows.append(f"| seconds a pair placed by a loose view, features choice against the fit's (`{b['command']}`, the "
                    f"{len(b['shapes'])} such CUTS pairs, one thread, same run; medians) | {len(b['rows'])} runs | "
                    f"{b['median']['features_s']:.2f} s | {b['median']['fit_s']:.2f} s (ratio "
                    f"{b['ratio_features_over_fit']:.2f}) | | — |")
    rows.append(f"| non-rigid ICP after the rigid fit (`nicp_look.py`, a look on {nl['n']} dev pairs in other poses, no rule) "
                f"| {nl['n']} | stiff {_f(nl['stiff'])}, stiff and longer {_f(nl['stiff_long'])}, soft {_f(nl['soft'])}, "
                f"softest {_f(nl['softest'])} | rigid image {_f(nl['rigid'])} | {_baselines(nl)} | — |")
    return "\n".join(rows)


def template_adapt() -> str:
    """Template adaptation (session 14): validation (reports/eval/nested/template_adapt*.json) and the
    held-out subjects' reading (reports/generalisation/loso_v7_adapt.json)."""
    t = _load("reports/eval/nested/template_adapt.json")
    tn = _load("reports/eval/nested/template_adapt_network.json")["per_set"]
    lo = _load("reports/generalisation/loso_v7_adapt.json")
    g = t["grid"]["settings"][t["grid"]["chosen"]]
    ps = t["per_set"]

    def row(label, b, base, adapted, net0=None, net1=None, extra=""):
        nets = f"{_f(net0)} / {_f(net1)}" if net0 is not None else ""
        return f"| {label} | {b} | {_f(base)} | {_f(adapted)} | {nets} | {_f(extra)} |"

    rows = ["| pairs (training-side validation unless said) | n | without adaptation | with `--adapt` | network alone "
            "without / with | all-ones |", "| --- | --- | --- | --- | --- | --- |",
            row(f"settings grid, chosen {t['grid']['chosen']} (self-pairs / steps / lr), network path, view step "
                "off", g["n"], g["base_pipe"], g["adapt_pipe"], g["base_net"], g["adapt_net"], g["all_ones"])]
    for key, label in (("fresh", "new procedural subjects (seed 2500), **the deciding set**, default pipeline"),
                       ("clean", "clean nested cuts (memorised full shapes; the guard), default pipeline"),
                       ("procedural", "procedural validation subjects, default pipeline"),
                       ("real", "real TOSCA poses (the shipped model trained on these subjects), default pipeline")):
        b = ps[key]
        rows.append(row(f"{label} (view step places {b['n'] - b['n_not_placed']})", b["n"], b["base"], b["adapted"],
                        extra=b["all_ones"]))
        if b["n_not_placed"]:
            u = b["not_placed"]
            rows.append(row("&nbsp;&nbsp;the same, the pairs the view step does not place", b["n_not_placed"],
                            u["base"], u["adapted"], u["base_net"], u["adapted_net"], u["all_ones"]))
    for key, label in (("fresh", "new procedural subjects, network path (view step off)"),
                       ("procedural", "procedural validation subjects, network path (view step off)")):
        if key in tn:
            b = tn[key]
            rows.append(row(f"{label}; better / worse by 0.01: {b['better']} / {b['worse']}", b["n"], b["base"],
                            b["adapted"], b["base_net"], b["adapted_net"], b["all_ones"]))
    readings = [(lo, "seventh")]
    v5 = REPO / "reports" / "generalisation" / "loso_v5_adapt.json"
    if v5.is_file():
        readings.append((json.loads(v5.read_text()), "fifth, the protocol's"))
    for r, recipe in readings:
        a, u = r["all"], r["not_placed"]
        rows.append(row(f"**test reading**: held-out subjects {', '.join(r['subjects'])} ({recipe} recipe's LOSO "
                        "models), default pipeline", a["n"], a["default"], a["adapted"], extra=a["all_ones"]))
        rows.append(row("&nbsp;&nbsp;the same, the pairs the view step does not place", u["n"], u["default"],
                        u["adapted"], u["network"], u["network_adapted"], u["all_ones"]))
    return "\n".join(rows)


def onnx_reassociation() -> str:
    """The spectral gradient (session 16) against the per-block gradient before it, both engines
    (bench/results/onnx_reassociation.json)."""
    d = _load("bench/results/onnx_reassociation.json")
    m, load = d["median"], d["machine"]["loadavg_before"][0]
    ms = lambda x: f"{1000 * x:.0f} ms"  # noqa: E731
    return "\n".join([
        f"| `{d['command'].strip()}` ({len(d['pairs'])} CUTS pairs, working resolution, 1 thread, medians; load "
        f"average {load:.2f} at the start) | torch eager | onnxruntime | torch eager / onnxruntime | float32 logits: "
        "largest error against float64 |", "| --- | --- | --- | --- | --- |",
        f"| **the model since session 16**: gradient as (G Phi) @ spec, G Phi once per shape | {ms(m['torch_s'])} | "
        f"{ms(m['ort_s'])} | {m['ratio_shipped']:.2f} | {m['max_abs_logit_error_f32_shipped']:.1e} |",
        f"| before: each block's sparse gradient of its diffused features | {ms(m['torch_per_block_s'])} | "
        f"{ms(m['ort_per_block_s'])} | {m['ratio_per_block']:.2f} | {m['max_abs_logit_error_f32_per_block']:.1e} |"])


TABLES = {"after_zoomout": after_zoomout, "session26_probe": session26_probe, "session26_subjects": session26_subjects, "session26_dropout": session26_dropout, "session26_dependence": session26_dependence, "session26": session26, "session26_ship": session26_ship, "descriptor_si": descriptor_si, "session25": session25, "session25_lr": session25_lr, "session25_long": session25_long, "session24": session24, "session24_probe": session24_probe, "session23": session23, "session21": session21, "session21_views": session21_views, "session21_fit": session21_fit, "session22_loso": session22_loso, "session20": session20, "session19": session19, "session18": session18, "second_opinion_image": second_opinion_image, "loso_second_opinion": loso_second_opinion, "second_opinion": second_opinion, "second_opinion_speed": second_opinion_speed, "proposals_fit": proposals_fit, "proposals_fit_ood": proposals_fit_ood, "template_adapt": template_adapt, "onnx_reassociation": onnx_reassociation, "axiomatic_gated": axiomatic_gated, "session13": session13, "session12": session12, "stopping": stopping, "synthetic": synthetic, "tosca": tosca, "refinement": refinement, "density": density, "demo": demo, "solver": solver, "generalisation": generalisation, "generalisation_subjects": generalisation_subjects,
          "generalisation_recipes": generalisation_recipes, "symmetry_flips": symmetry_flips, "train_fit": train_fit, "refine_k": refine_k,
          "region_spectra": region_spectra,
          "cuts_nested": cuts_nested, "cuts_multistart": cuts_multistart, "cost_vs_truth": cost_vs_truth,
          "multistart_selection": multistart_selection, "onnx": onnx,
          "spectral_calibration": spectral_calibration, "train_subnormal": train_subnormal,
          "dual_after_zoomout": dual_after_zoomout, "multistart_coverage": multistart_coverage, "si_noise": si_noise, "multistart_boundary": multistart_boundary, "refine_mode_noise": refine_mode_noise, "area_weight": area_weight, "dual_acceptance": dual_acceptance, "dual_area_cut": dual_area_cut, "tta_resolution": tta_resolution, "dual_from_truth": dual_from_truth, "dual_after_default": dual_after_default, "multistart_network_choice": multistart_network_choice, "descriptor_robustness": descriptor_robustness, "proposals": proposals, "proposals_ood": proposals_ood, "scan_views": scan_views, "rigid_gate": rigid_gate, "cuts_gated": cuts_gated, "views_speed": views_speed,
          "multistart_speed": multistart_speed}
_BLOCK = re.compile(r"(<!-- table:(?P<name>[\w-]+) -->\n)(?P<body>.*?)(\n<!-- /table:(?P=name) -->)", re.S)


def render(text: str) -> tuple[str, list[str]]:
    """(text with every block regenerated, names of blocks whose content changed). An empty block
    (its markers on consecutive lines) counts as changed: the block pattern needs a body to match."""
    changed = [f"{m.group(1)} (empty)" for m in re.finditer(r"<!-- table:([\w-]+) -->\n<!-- /table:\1 -->", text)]

    def sub(m):
        body = TABLES[m.group("name")]()
        if body != m.group("body"):
            changed.append(m.group("name"))
        return m.group(1) + body + m.group(4)

    return _BLOCK.sub(sub, text), changed


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--check", action="store_true")
    p.add_argument("--readme", default=str(REPO / "README.md"))
    a = p.parse_args(argv)
    path = Path(a.readme)
    text, changed = render(path.read_text())
    if a.check:
        if changed:
            print(f"{path}: generated tables out of date: {changed} (run python reports/tables.py)", file=sys.stderr)
            return 1
        return 0
    path.write_text(text)
    print(f"{path}: regenerated {changed or 'nothing (up to date)'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
