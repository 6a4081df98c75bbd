"""``mmpartial inspect --data-root ...``: check and show the SHREC'16 cuts ground truth.

Prints, per class, shape and vertex counts, the ground-truth area ratios (mass-weighted area of
the full-shape region over the partial shape's area), boundary agreement and fold membership;
writes ``gt_area.json`` (per-shape numbers and a summary) and a PNG of partial shapes beside
their full shapes with the ground-truth region coloured. The command, ``mmpartial inspect`` (also
``python -m mmpartial.data.inspect``), is :mod:`mmpartial.commands.inspect`.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..operators import face_areas, lumped_mass
from . import groundtruth as G
from .folds import fold_of
from .shrec16 import list_cuts, parse_name, read_file_faces, read_full, read_partial_gt


def resolve_root(path) -> Path:
    """Accept the SHREC'16 folder itself or a data folder holding ``shrec16/``."""
    path = Path(path)
    if (path / "cuts").is_dir():
        return path
    if (path / "shrec16" / "cuts").is_dir():
        return path / "shrec16"
    raise FileNotFoundError(f"{path}: neither it nor {path / 'shrec16'} holds SHREC'16 cuts/ and null/")


def shape_record(full, file_F, partial, gt, mass_full) -> tuple[dict, np.ndarray, np.ndarray]:
    """Numbers of one cut for one ground truth: (record, mask, mapped points)."""
    X = G.points_from_barycentric(full.V, file_F, gt.tri, gt.weights)
    mask, info = G.region_from_image(full, X, partial.F, return_info=True)
    pa = float(face_areas(partial.V, partial.F).sum())
    rec = {
        "area_ratio": float(mass_full[mask].sum() / pa),
        "image_area_ratio": info.image_area / pa,
        "region_fraction": float(mass_full[mask].sum() / mass_full.sum()),
        "holes_filled": info.holes_filled,
        "pockets_filled": info.pockets_filled,
        "islands_removed": info.islands_removed,
    }
    ag = G.boundary_agreement(full, mask, X, partial.F)
    rec.update({f"boundary_{k}": v for k, v in ag.items() if k != "h"})
    bedges, _ = G.image_boundary(partial.F, partial.n_vertices)
    length = float(np.linalg.norm(X[bedges[:, 0]] - X[bedges[:, 1]], axis=1).sum())
    # region area beyond the image, as a band along the mapped boundary, in full edge lengths
    rec["excess_band_width"] = (float(mass_full[mask].sum()) - info.image_area) / max(length * ag["h"], 1e-300)
    return rec, mask, X


def inspect_shrec16(root, names=None, sym: bool = True, progress: bool = False, baselines: bool = False,
                    seed: int = 0) -> dict:
    """Per-shape ground-truth numbers for the SHREC'16 cuts (see module docstring); with
    ``baselines`` also :func:`mmpartial.scores.trivial_baselines` per shape (seeded by ``seed``)."""
    root = resolve_root(root)
    names = list_cuts(root) if names is None else list(names)
    fulls, shapes, masks = {}, [], {}
    it = names
    if progress:
        from tqdm import tqdm

        it = tqdm(names, desc="inspect")
    for name in it:
        cls, _ = parse_name(name)
        if cls not in fulls:
            full = read_full(root, cls)
            fulls[cls] = (full, read_file_faces(root / "null" / f"{cls}.off"), lumped_mass(full.V, full.F))
        full, file_F, mass = fulls[cls]
        partial, gt, gsym = read_partial_gt(root, name, file_F)
        rec, mask, _ = shape_record(full, file_F, partial, gt, mass)
        rec = {"name": name, "cls": cls, "fold": fold_of(name), "n_partial": partial.n_vertices,
               "n_full": full.n_vertices, **rec}
        if sym and gsym is not None:
            rsym, _, _ = shape_record(full, file_F, partial, gsym, mass)
            rec["sym_area_ratio"] = rsym["area_ratio"]
            rec["sym_holes_filled"] = rsym["holes_filled"]
            rec["sym_islands_removed"] = rsym["islands_removed"]
        if baselines:
            from ..scores import trivial_baselines

            tb = trivial_baselines(mask, mass=mass, F=full.F, V=full.V, seed=seed)
            rec["baseline_all_ones_iou"] = tb["all_ones_iou"]
            rec["baseline_random_region_iou"] = tb["random_region_iou"]
        shapes.append(rec)
        masks[name] = mask
    return {"shapes": shapes, "summary": summarize(shapes), "masks": masks}


def _stats(x) -> dict:
    x = np.asarray(x, dtype=np.float64)
    return {"median": float(np.median(x)), "min": float(x.min()), "max": float(x.max()),
            "p05": float(np.percentile(x, 5)), "p95": float(np.percentile(x, 95))}


def summarize(shapes) -> dict:
    """Area-ratio statistics overall and per class, fold counts, clean-up counts."""
    out = {"n_shapes": len(shapes), "area_ratio": _stats([s["area_ratio"] for s in shapes]),
           "image_area_ratio": _stats([s["image_area_ratio"] for s in shapes]),
           "mask_over_image": _stats([s["area_ratio"] / s["image_area_ratio"] for s in shapes]),
           "excess_band_width": _stats([s["excess_band_width"] for s in shapes]),
           "holes_filled_total": int(sum(s["holes_filled"] for s in shapes)),
           "pockets_filled_total": int(sum(s["pockets_filled"] for s in shapes)),
           "islands_removed_total": int(sum(s["islands_removed"] for s in shapes)),
           "boundary_forward_p95": _stats([s["boundary_forward_p95"] for s in shapes]),
           "boundary_backward_p95": _stats([s["boundary_backward_p95"] for s in shapes]),
           "per_class": {}}
    if all("sym_area_ratio" in s for s in shapes):
        out["sym_area_ratio"] = _stats([s["sym_area_ratio"] for s in shapes])
    if all("baseline_all_ones_iou" in s for s in shapes):
        out["baselines_mean_iou"] = {
            "all_ones": float(np.mean([s["baseline_all_ones_iou"] for s in shapes])),
            "random_connected_region": float(np.mean([s["baseline_random_region_iou"] for s in shapes]))}
    worst = max(shapes, key=lambda s: abs(np.log(s["area_ratio"])))
    out["worst"] = {"name": worst["name"], "area_ratio": worst["area_ratio"], "image_area_ratio": worst["image_area_ratio"]}
    for cls in sorted({s["cls"] for s in shapes}):
        ss = [s for s in shapes if s["cls"] == cls]
        out["per_class"][cls] = {
            "n_shapes": len(ss), "n_full": ss[0]["n_full"],
            "n_partial_min": min(s["n_partial"] for s in ss), "n_partial_max": max(s["n_partial"] for s in ss),
            "area_ratio": _stats([s["area_ratio"] for s in ss]),
            "folds": {str(k): [str(i) for i in sorted(int(s["name"].rsplit("_", 1)[1]) for s in ss if s["fold"] == k)] for k in range(3)},
        }
    return out


def print_report(result, out=None) -> None:
    out = sys.stdout if out is None else out  # bound late: callers may swap sys.stdout
    sm = result["summary"]
    print(f"{'class':<10} {'shapes':>6} {'full V':>7} {'partial V':>12} {'area ratio med [min, max]':>28}  "
          f"folds 0/1/2 (shape i)", file=out)
    for cls, c in sm["per_class"].items():
        a = c["area_ratio"]
        folds = " / ".join(",".join(c["folds"][str(k)]) for k in range(3))
        print(f"{cls:<10} {c['n_shapes']:>6} {c['n_full']:>7} {c['n_partial_min']:>5}-{c['n_partial_max']:<6} "
              f"{a['median']:>10.3f} [{a['min']:.3f}, {a['max']:.3f}]  {folds}", file=out)
    a, im, mi = sm["area_ratio"], sm["image_area_ratio"], sm["mask_over_image"]
    print(f"all {sm['n_shapes']}: region area / partial area  median {a['median']:.3f}, min {a['min']:.3f}, "
          f"max {a['max']:.3f}; worst {sm['worst']['name']} ({sm['worst']['area_ratio']:.3f})", file=out)
    print(f"       image area / partial area   median {im['median']:.3f}, min {im['min']:.3f}, max {im['max']:.3f} "
          f"(the map's own stretch)", file=out)
    print(f"       region area / image area    median {mi['median']:.3f}, min {mi['min']:.3f}, max {mi['max']:.3f} "
          f"(vertex-mass discretisation at the boundary)", file=out)
    e = sm["excess_band_width"]
    print(f"       (region - image) area / (mapped boundary length x full edge)  median {e['median']:.2f}, "
          f"p05 {e['p05']:.2f}, p95 {e['p95']:.2f}", file=out)
    if "sym_area_ratio" in sm:
        s = sm["sym_area_ratio"]
        print(f"       symmetric gt: region / partial median {s['median']:.3f}, min {s['min']:.3f}, max {s['max']:.3f}", file=out)
    print(f"clean-up over all shapes: {sm['holes_filled_total']} sampling holes filled, {sm['pockets_filled_total']} "
          f"pockets (<= 4 vertices at the cut) filled, {sm['islands_removed_total']} islands removed", file=out)
    if "baselines_mean_iou" in sm:
        bl = sm["baselines_mean_iou"]
        print(f"trivial baselines, mean IoU: all-ones mask {bl['all_ones']:.3f}, random connected region of the "
              f"ground truth's area {bl['random_connected_region']:.3f}", file=out)
    f, b = sm["boundary_forward_p95"], sm["boundary_backward_p95"]
    print(f"boundary (units of full median edge): mapped partial boundary -> mask boundary p95 median {f['median']:.2f} "
          f"(max {f['max']:.2f}); mask boundary -> mapped partial boundary p95 median {b['median']:.2f} (max {b['max']:.2f})",
          file=out)


def render_examples(root, result, path, names=None) -> list[str]:
    """PNG: for one cut per class, the partial shape and the full shape with its region in red."""
    from ..io import read_mesh
    from ..viz import render_masks

    root = resolve_root(root)
    shapes = result["shapes"]
    if names is None:
        by_cls = {}
        for s in shapes:
            by_cls.setdefault(s["cls"], s["name"])
        names = list(by_cls.values())
    panels, fulls = [], {}
    for name in names:
        cls, _ = parse_name(name)
        fulls.setdefault(cls, read_full(root, cls))
        partial = read_mesh(root / "cuts" / f"{name}.off", quiet=True)
        rec = next(s for s in shapes if s["name"] == name)
        panels.append((partial.V, partial.F, None, f"{name} (partial)"))
        panels.append((fulls[cls].V, fulls[cls].F, result["masks"][name],
                       f"{cls}: gt region, area ratio {rec['area_ratio']:.3f}"))
    render_masks(path, panels, ncols=4, title="SHREC'16 cuts: partial shape | full shape with ground-truth region (red)")
    return names


if __name__ == "__main__":  # ``python -m mmpartial.data.inspect``: the command (mmpartial.commands.inspect)
    from mmpartial.commands.inspect import main

    sys.exit(main())
