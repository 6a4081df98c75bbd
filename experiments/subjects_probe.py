"""Diagnosis (session 26): does subject variety teach the mask to depend on the partial for a new subject?

    bash reports/generalisation/probe_subjects.sh      # the training (cat held out + 36 procedural subjects)
    python experiments/subjects_probe.py               # -> reports/generalisation/subjects_probe.json (+ _per_shape.jsonl)

``partial_dependence_probe.py`` found the eighth recipe's models returning about one region per unseen shape
whatever the partial (cat model: margin 0.017 of a prediction's own truth over the other partials' truths).
The same measurement, on the same 12 unseen procedural subjects (``synthetic_subjects(63)``, ``(64)``, 8
partials each), for the eighth recipe's cat model and for ``runs/probe_subjects/ckpt/loso_cat.ckpt``: the
eighth recipe with 36 procedural training subjects of the same six kinds (seeds 65-70, 8 draws each). Reading
fixed before the training (``probe_subjects.sh``): a margin of at least 0.10 with the procedural subjects says
that many subjects of a kind teach matching within it; less says subject variety alone does not. A diagnosis:
it chooses nothing.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

from experiments.partial_dependence_probe import KEYS, PROCEDURAL, partials, shape_record  # noqa: E402

OUT = REPO / "reports" / "generalisation" / "subjects_probe.json"
LINES = REPO / "reports" / "generalisation" / "subjects_probe_per_shape.jsonl"
MODELS = {"v8": REPO / "checkpoints" / "loso_v8" / "loso_cat.ckpt",
          "v8_procedural36": REPO / "runs" / "probe_subjects" / "ckpt" / "loso_cat.ckpt"}
MARGIN = 0.10


def main() -> int:
    from experiments.pair_sets import initializer
    from mmpartial.data.sources import subject_index, synthetic_subjects

    done = {(r["model"], r["shape"]) for r in map(json.loads, LINES.open())} if LINES.is_file() else set()
    with LINES.open("a") as f:
        for seed in PROCEDURAL:
            for name, subject in sorted(synthetic_subjects(seed).items()):
                full, samples = partials(subject, subject_index(name))
                for model, ckpt in MODELS.items():
                    if (model, name) in done:
                        continue
                    row = {"model": model, "shape": name, **shape_record(initializer(ckpt), full, samples)}
                    print(json.dumps(row), file=f, flush=True)
                    print(model, name, {k: round(row[k], 3) for k in KEYS}, flush=True)
    rows = [json.loads(line) for line in LINES.open()]
    out = {"command": "bash reports/generalisation/probe_subjects.sh && python experiments/subjects_probe.py",
           "reading": f"margin (specificity) >= {MARGIN} with the procedural training subjects: subject variety teaches "
                      "matching within a kind",
           "models": {m: {"n_shapes": len(rs), **{k: float(np.mean([r[k] for r in rs])) for k in KEYS}}
                      for m in MODELS for rs in [[r for r in rows if r["model"] == m]]}}
    out["margin_reached"] = out["models"]["v8_procedural36"]["specificity"] >= MARGIN
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
