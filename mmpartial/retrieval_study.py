"""The retrieval study behind ``mmpartial retrieval``: descriptors of a labelled collection over an
alpha sweep, their scores, the MDS and separation pictures, ``summary.json`` and per-shape records.
"""
from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from .cache import OperatorCache
from .descriptors import DEFAULT_K, DEFAULT_N_VERTICES, combine, compute_collection
from .operators import DEFAULT_ALPHA, DEFAULT_EPS
from .retrieval_scores import (
    FOCUS_CLASSES, classical_mds, cluster_agreement, descriptor_distances, per_query, retrieval_scores, separation_ratio,
    subset_scores,
)


def _class_colors(classes):
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    return {c: cmap(i % 10) for i, c in enumerate(classes)}


def plot_mds(path, embeddings: dict, labels, title: str | None = None) -> None:
    """PNG of 2D embeddings side by side, one panel per ``{caption: (N, 2)}``, coloured by class."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = np.asarray(labels)
    classes = sorted(set(labels.tolist()))
    colors = _class_colors(classes)
    fig, axes = plt.subplots(1, len(embeddings), figsize=(4.2 * len(embeddings), 4.4), squeeze=False)
    for ax, (caption, X) in zip(axes[0], embeddings.items()):
        for c in classes:
            sel = labels == c
            ax.scatter(X[sel, 0], X[sel, 1], s=28, color=colors[c], label=c, edgecolors="k", linewidths=0.3)
        ax.set_title(caption, fontsize=10)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_aspect("equal", adjustable="datalim")
    axes[0][-1].legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=9, frameon=False)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def plot_separation(path, alphas, curves: dict, title: str | None = None,
                    ylabel: str = "separation / separation at alpha = 0", scores: dict | None = None) -> None:
    """PNG of ``{name: (len(alphas),) values}`` against alpha (paper Fig. 5); with ``scores``
    (``{label: values}``, e.g. mAP per alpha) a second panel shows them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ncols = 1 if scores is None else 2
    fig, axes = plt.subplots(1, ncols, figsize=(5.2 * ncols, 3.9), squeeze=False)
    styles = {"lbo": dict(ls="--", color="0.4"), "si": dict(marker="s", color="tab:orange"),
              "both": dict(marker="o", color="tab:blue")}
    ax = axes[0][0]
    for name, values in curves.items():
        ax.plot(alphas, values, label=name, **styles.get(name, dict(marker=".")))
    ax.set_xlabel("alpha")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9)
    if title:
        ax.set_title(title, fontsize=10)
    if scores is not None:
        ax = axes[0][1]
        for label, values in scores.items():
            name = label.split()[-1]
            ls = ":" if label.startswith("nn") else "-"
            st = dict(styles.get(name, {}))
            st["ls"] = "--" if name == "lbo" else ls
            ax.plot(alphas, values, label=label, **st)
        ax.set_xlabel("alpha")
        ax.set_ylabel("retrieval score")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title("mAP (solid) and 1-NN accuracy (dotted)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _scores_for(D, labels, focus) -> dict:
    s = retrieval_scores(D, labels)
    s.update(cluster_agreement(D, labels))
    sub = subset_scores(D, labels, focus)
    if sub is not None:
        s["focus"] = sub
    return s


def retrieval_study(data: dict, alpha: float = DEFAULT_ALPHA, focus=FOCUS_CLASSES) -> dict:
    """Scores per descriptor at ``alpha`` and per alpha of the sweep, from :func:`compute_collection`.

    ``separation_normalised`` divides a descriptor's separation ratio by its value at alpha = 0
    (where SI-LBO = LBO, so the SI and dual descriptors reduce to the LBO one).
    """
    labels = data["labels"]
    alpha = float(alpha)
    D_lbo = descriptor_distances(data["lbo"])
    base = separation_ratio(D_lbo, labels)  # every descriptor's alpha = 0 value
    per_descriptor = {
        "lbo": _scores_for(D_lbo, labels, focus),
        "si": _scores_for(descriptor_distances(data["si"][alpha]), labels, focus),
        "both": _scores_for(descriptor_distances(combine(data["lbo"], data["si"][alpha])), labels, focus),
        "sfm": _scores_for(descriptor_distances(data["sfm"]), labels, focus),
    }
    for name in ("lbo", "si", "both"):
        per_descriptor[name]["separation_normalised"] = per_descriptor[name]["separation"] / base
    per_alpha = []
    for a in sorted(data["si"]):
        D_si = descriptor_distances(data["si"][a])
        D_both = descriptor_distances(combine(data["lbo"], data["si"][a]))
        row = {"alpha": a, "si": _scores_for(D_si, labels, focus), "both": _scores_for(D_both, labels, focus)}
        for name in ("si", "both"):
            row[name]["separation_normalised"] = row[name]["separation"] / base
        per_alpha.append(row)
    both, lbo, si = (per_descriptor[n]["separation"] for n in ("both", "lbo", "si"))
    claims = {
        "both_separates_better_than_lbo": bool(both > lbo),
        "both_separates_better_than_si": bool(both > si),
    }
    if "focus" in per_descriptor["both"]:
        claims["focus_classes_separate_clusters_both"] = per_descriptor["both"]["focus"]["exact"]
        claims["focus_nn_accuracy_both"] = per_descriptor["both"]["focus"]["nn_accuracy"]
    return {"alpha": alpha, "per_descriptor": per_descriptor, "per_alpha": per_alpha, "claims": claims}


def parse_alphas(text: str) -> list[float]:
    """``"0,0.1,...,1"`` (or with the ellipsis character) -> [0.0, 0.1, ..., 1.0]; plain lists too."""
    parts = [p.strip() for p in text.replace("\u2026", "...").split(",") if p.strip()]
    if "..." in parts:
        i = parts.index("...")
        if i < 2 or i != len(parts) - 2:
            raise ValueError(f"--alphas {text!r}: write 'a,b,...,c' (two values, '...', the last)")
        a, b, c = float(parts[i - 2]), float(parts[i - 1]), float(parts[i + 1])
        step = b - a
        if step <= 0:
            raise ValueError(f"--alphas {text!r}: the step must be positive")
        n = int(round((c - a) / step))
        if not np.isclose(a + n * step, c):
            raise ValueError(f"--alphas {text!r}: {c} is not on the grid {a} + i * {step}")
        values = [float(p) for p in parts[: i - 2]] + [round(a + j * step, 10) for j in range(n + 1)]
    else:
        values = [float(p) for p in parts]
    for v in values:
        if not 0.0 <= v <= 1.0:
            raise ValueError(f"--alphas: {v} is outside [0, 1]")
    if not values:
        raise ValueError("--alphas: no values")
    return sorted(set(values))


def _read_labels(spec: str) -> dict | None:
    if spec == "from-filename":
        return None
    path = Path(spec)
    if not path.is_file():
        raise ValueError(f"--labels {spec!r}: neither 'from-filename' nor a file")
    if path.suffix.lower() == ".json":
        return {str(k): str(v) for k, v in json.loads(path.read_text()).items()}
    labels = {}
    for line_no, line in enumerate(path.read_text().splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = [p.strip() for p in line.replace("\t", ",").split(",")]
        if len(parts) != 2:
            raise ValueError(f"{path}:{line_no}: expected 'name,class', got {line!r}")
        labels[parts[0]] = parts[1]
    return labels


def machine_info() -> dict:
    return {"platform": platform.platform(), "python": platform.python_version(),
            "cpu_count": os.cpu_count(), "processor": platform.processor() or platform.machine()}


def run_retrieval(shapes_source, out_dir, k=DEFAULT_K, alphas=None, alpha=DEFAULT_ALPHA, eps=DEFAULT_EPS,
                  bc="neumann", n_vertices=DEFAULT_N_VERTICES, labels="from-filename", cache=None,
                  command=None, progress=False, save_descriptors=False) -> dict:
    """Read a labelled collection, compute descriptors, write ``summary.json`` and the PNGs to ``out_dir``.

    With ``save_descriptors`` also ``descriptors.npz`` (names, labels, lbo (N, k), alphas, si (A, N, k),
    sfm (N, k, k)). Returns the summary dict.
    """
    from .data.tosca import default_extract_dir, is_archive, load_shapes

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    alphas = list(alphas) if alphas is not None else [0.0, alpha, 1.0]
    t0 = time.perf_counter()
    extract_dir = None
    if cache is not None and Path(shapes_source).is_file() and is_archive(shapes_source):
        root = cache.root if isinstance(cache, OperatorCache) else Path(cache)
        extract_dir = root / "shapes" / default_extract_dir(shapes_source).name
    shapes = load_shapes(shapes_source, labels=_read_labels(labels), extract_dir=extract_dir)
    t_read = time.perf_counter() - t0
    data = compute_collection(shapes, k=k, alphas=alphas, alpha=alpha, eps=eps, bc=bc,
                              n_vertices=n_vertices, cache=cache, progress=progress)
    t_desc = time.perf_counter() - t0 - t_read
    study = retrieval_study(data, alpha=alpha)
    lab = data["labels"]
    classes = {c: int((lab == c).sum()) for c in sorted(set(lab.tolist()))}
    note = f"{len(shapes)} shapes, {len(classes)} classes"
    if "tosca" in str(shapes_source).lower() and "gorilla" not in classes:
        note += "; TOSCA without its 4 gorilla shapes (no full-resolution copy), so 8 classes, not 9"

    embeddings = {
        "LBO only": classical_mds(descriptor_distances(data["lbo"])),
        f"SI-LBO only (alpha={alpha:g})": classical_mds(descriptor_distances(data["si"][float(alpha)])),
        f"both (alpha={alpha:g})": classical_mds(descriptor_distances(combine(data["lbo"], data["si"][float(alpha)]))),
    }
    plot_mds(out_dir / "mds.png", embeddings, lab, title=f"classical MDS of descriptor distances, k={k}\n{note}")
    sweep = [r["alpha"] for r in study["per_alpha"]]
    plot_separation(
        out_dir / "separation_vs_alpha.png", sweep,
        {"both": [r["both"]["separation_normalised"] for r in study["per_alpha"]],
         "si": [r["si"]["separation_normalised"] for r in study["per_alpha"]],
         "lbo": [1.0] * len(sweep)},
        title=f"class separation vs alpha, k={k} ({len(classes)} classes)",
        scores={"mAP both": [r["both"]["map"] for r in study["per_alpha"]],
                "mAP si": [r["si"]["map"] for r in study["per_alpha"]],
                "mAP lbo": [study["per_descriptor"]["lbo"]["map"]] * len(sweep),
                "nn both": [r["both"]["nn_accuracy"] for r in study["per_alpha"]],
                "nn si": [r["si"]["nn_accuracy"] for r in study["per_alpha"]],
                "nn lbo": [study["per_descriptor"]["lbo"]["nn_accuracy"]] * len(sweep)},
    )
    summary = {
        "command": command,
        "source": str(shapes_source),
        "note": note,
        "classes": classes,
        "shapes": [{"name": n, "cls": c, "n_vertices_full": int(nf), "n_vertices_used": int(nu)}
                   for n, c, nf, nu in zip(data["names"], lab.tolist(), data["n_vertices_full"], data["n_vertices"])],
        "params": {"k": k, "bc": bc, "drop_zero_eigenvalue": bc == "neumann", "normalisation": "L2 per metric",
                   "distance": "euclidean (sfm: frobenius of |C|)", "eps": eps, "alpha": alpha,
                   "alphas": sorted(data["si"]), "decimation_target_vertices": n_vertices,
                   "focus_classes": list(FOCUS_CLASSES)},
        **study,
        "seconds": {"read": t_read, "descriptors": t_desc, **data["seconds"]},
        "machine": machine_info(),
    }
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    # per-shape records of the per-descriptor table (its nn_accuracy and map are their means)
    dists = {"lbo": descriptor_distances(data["lbo"]), "si": descriptor_distances(data["si"][float(alpha)]),
             "both": descriptor_distances(combine(data["lbo"], data["si"][float(alpha)])),
             "sfm": descriptor_distances(data["sfm"])}
    lines = [json.dumps({"descriptor": name, "alpha": float(alpha), **r})
             for name, D in dists.items() for r in per_query(D, lab, data["names"])]
    (out_dir / "per_shape.jsonl").write_text("\n".join(lines) + "\n")
    if save_descriptors:
        np.savez_compressed(
            out_dir / "descriptors.npz", names=np.asarray(data["names"]), labels=lab, lbo=data["lbo"],
            alphas=np.asarray(sorted(data["si"])), si=np.stack([data["si"][a] for a in sorted(data["si"])]),
            sfm=data["sfm"], sfm_alpha=np.float64(alpha),
        )
    return summary
