"""Would more starts help the full multi-start? (issue 13: "better starts (coverage) more than a better
selection")

    python experiments/multistart_coverage.py        # -> reports/eval/multistart/coverage.json, coverage.png
    python experiments/multistart_coverage.py plot   # redraw coverage.png from the JSON

``experiments/multistart_selection.py`` recorded every one of the 41 converged starts of the full
search (10 farthest-point centres x 2 widths x {ball, complement} + 1 descriptor start) on the 32
nested validation pairs and the 120 CUTS shapes (``selection_per_pair.jsonl``). The centres are a
farthest-point sequence, so its first n centres are the n-centre search. This recomputes the
sequence (``mmpartial.multistart.multistart_inits``' rule on each pair's working mesh) and scores, for
n = 1 ... 10 centres (plus the descriptor start), the SHOT choice among their starts and the oracle
(the best start by ground truth: a bound, not a method). No start is re-run. If the oracle and the
SHOT choice still rise steeply at 10 centres, more centres are worth their cost; if they flatten,
coverage by more balls of the same kind is not what the search lacks. Validation decides; the CUTS
curve is reported beside it.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.multistart_selection import LINES as RECORDS  # noqa: E402
from experiments.multistart_selection import samples  # noqa: E402

OUT = REPO / "reports" / "eval" / "multistart" / "coverage.json"
PNG = OUT.with_suffix(".png")


def centre_order(partial, full) -> list[int]:
    """The farthest-point centres of the full search on this pair's working mesh, in sequence order."""

    from mmpartial.align import Refiner
    from mmpartial.graph import geodesic_centres
    from mmpartial.multistart import full_search
    from mmpartial.pipeline import normalize_pair

    p_n, f_n, _ = normalize_pair(partial, full)
    b = Refiner(p_n, f_n, full_search()).work.bundle
    return [int(c) for c in geodesic_centres(b.V, b.F, full_search().n_centres)[0]]


def centre_of(start: str):
    """The centre vertex of a start name (``bump123_w0.6``, ``neg88_w1.2``), None for the descriptor start."""
    if start == "descriptor":
        return None
    return int(start.split("_")[0].removeprefix("bump").removeprefix("neg"))


def curves(record: dict, order: list[int]) -> dict:
    """{"shot": [...], "oracle": [...]}: IoU with the first n centres' starts (+ descriptor), n = 1..len(order)."""
    out = {"shot": [], "oracle": []}
    for n in range(1, len(order) + 1):
        keep = set(order[:n])
        st = [s for s in record["starts"] if centre_of(s["start"]) is None or centre_of(s["start"]) in keep]
        out["shot"].append(min(st, key=lambda s: s["shot"])["iou"])
        out["oracle"].append(max(s["iou"] for s in st))
    return out


def plot(summary: dict, path: Path) -> None:
    """SHOT choice and oracle against the number of centres, one colour per set."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    for (name, v), colour in zip(summary["sets"].items(), ("tab:blue", "tab:orange")):
        ax.plot(v["n_centres"], v["oracle"], "--", color=colour, label=f"{name} ({v['n']}): best start (bound)")
        ax.plot(v["n_centres"], v["shot"], "-o", color=colour, ms=3, label=f"{name}: SHOT choice")
    ax.set_xlabel("farthest-point centres (4 n + 1 starts)")
    ax.set_ylabel("mean IoU")
    ax.set_title("full multi-start: more starts raise the bound, not the choice", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    if argv and argv[0] == "plot":  # redraw from the committed JSON
        plot(json.loads(OUT.read_text()), PNG)
        return 0
    records = {(r["set"], r["name"]): r for r in map(json.loads, RECORDS.open())}
    summary = {"command": "python experiments/multistart_coverage.py", "records": str(RECORDS.relative_to(REPO)),
               "sets": {}}
    for set_name in ("validation", "cuts"):
        per = []
        for name, partial, full, _ in samples(set_name):
            rec = records.get((set_name, name))
            if rec is None:
                continue
            order = centre_order(partial, full)
            missing = {centre_of(s["start"]) for s in rec["starts"]} - set(order) - {None}
            if missing:
                raise RuntimeError(f"{name}: recorded centres {sorted(missing)} are not the recomputed sequence {order}")
            per.append(curves(rec, order))
            print(set_name, name, [round(x, 2) for x in per[-1]["oracle"]], flush=True)
        summary["sets"][set_name] = {"n": len(per), "n_centres": list(range(1, len(per[0]["shot"]) + 1)),
                                     **{k: [float(np.mean([p[k][i] for p in per])) for i in range(len(per[0][k]))]
                                        for k in ("shot", "oracle")}}
    OUT.write_text(json.dumps(summary, indent=1) + "\n")
    plot(summary, PNG)
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
