"""Diagnosis (session 26): does the network's mask on a full shape it has not seen depend on the partial?

A network that matches puts each partial's region where that partial is; one that has learned "a body-sized
region of a shape like this" returns about the same region for every partial. For the eighth recipe's
leave-one-subject-out models (cat and michael held out, ``checkpoints/loso_v8``), on procedural subjects no
model trained on and no earlier validation drew (``synthetic_subjects(63)``, ``(64)``: 12 subjects), each
subject's rest pose is the full shape of 8 engine partials (the four kinds twice, cut from its two other
poses; seeds ``[9100, subject, i]``, the validation sets' partiality settings). Per full shape and model:

* ``own``: the mean IoU of each partial's predicted region (threshold 0.5) with its own true region;
* ``others``: the mean IoU of each predicted region with the *other* partials' true regions;
* ``specificity`` = own - others: how much better a prediction fits its own partial than the partial next
  to it (0: the prediction carries nothing of its partial); the same for the true regions themselves
  (``truth_others``: how alike the 8 true regions are) and for the all-ones mask (specificity 0 by
  construction, own = others = its IoU);
* ``predicted_alike``: the mean pairwise IoU of the 8 predicted regions, beside ``truth_alike`` for the
  true ones.

Control (``seen``): the same on the real subjects each model *trained on* (its seven training subjects' TOSCA
templates, first pose as the full shape, the partials cut from two other poses; seed 9100 draws, none a
training or test draw): does the network condition its mask on the partial where it knows the shape?

It chooses nothing; it says whether the next lever is the way the partial conditions the mask (the
architecture) or what the features can tell apart.

    python experiments/partial_dependence_probe.py      # -> reports/generalisation/partial_dependence_probe.json
"""
from __future__ import annotations

import itertools
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

OUT = REPO / "reports" / "generalisation" / "partial_dependence_probe.json"
LINES = REPO / "reports" / "generalisation" / "partial_dependence_probe_per_shape.jsonl"
PROCEDURAL, SEED, N_PARTIALS, SETS = (63, 64), 9100, 8, ("cat", "michael")
KEYS = ("own", "others", "specificity", "truth_others", "truth_specificity", "predicted_alike", "truth_alike",
        "all_ones")


def partials(subject: dict, si: int):
    from validate import SETTINGS

    from mmpartial.data.partiality import KINDS, PartialitySettings, make_partial

    settings = PartialitySettings.from_dict(SETTINGS)
    full, sources = subject["poses"][0], subject["poses"][1:]
    return full, [make_partial(sources[i % len(sources)], KINDS[i % len(KINDS)], [SEED, si, i], settings, full=full)
                  for i in range(N_PARTIALS)]


def shape_record(init, full, samples) -> dict:
    from mmpartial.operators import lumped_mass
    from mmpartial.scores import iou

    mass = lumped_mass(full.V, full.F)
    pred = [init.predict(s.partial, s.full).mask for s in samples]
    gt = [s.gt_full for s in samples]
    n = len(samples)
    M = np.array([[iou(pred[i], gt[j], mass) for j in range(n)] for i in range(n)])
    T = np.array([[iou(gt[i], gt[j], mass) for j in range(n)] for i in range(n)])
    off = ~np.eye(n, dtype=bool)
    pairs = list(itertools.combinations(range(n), 2))
    own, others, t_others = float(np.diag(M).mean()), float(M[off].mean()), float(T[off].mean())
    return {"own": own, "others": others, "specificity": own - others, "truth_others": t_others,
            "truth_specificity": 1.0 - t_others,
            "predicted_alike": float(np.mean([iou(pred[i], pred[j], mass) for i, j in pairs])),
            "truth_alike": float(np.mean([T[i, j] for i, j in pairs])),
            "all_ones": float(np.mean([iou(np.ones_like(g), g, mass) for g in gt])),
            "kinds": [s.meta["kind"] for s in samples]}


def subjects():
    """(role, subject name, subject) of the procedural subjects, then the real ones (role ``seen``)."""
    from mmpartial.cache import OperatorCache
    from mmpartial.data.sources import load_subjects, synthetic_subjects

    for seed in PROCEDURAL:
        for name, subject in sorted(synthetic_subjects(seed).items()):
            yield "unseen", name, subject
    real = load_subjects(REPO.parent / "shared" / "data" / "tosca" / "tosca_hires_76.tar.xz", None, 6000, OperatorCache())
    for name, subject in sorted(real.items()):
        yield "seen", name, subject


def main() -> int:
    from experiments.pair_sets import initializer
    from mmpartial.data.sources import subject_index

    done = {(r["set"], r["shape"]) for r in map(json.loads, LINES.open())} if LINES.is_file() else set()
    with LINES.open("a") as f:
        for role, name, subject in subjects():
            full, samples = partials(subject, subject_index(name))
            for which in SETS:
                if (which, name) in done or which == name:  # a real subject only with the model that trained on it
                    continue
                init = initializer(REPO / "checkpoints" / "loso_v8" / f"loso_{which}.ckpt")
                row = {"set": which, "role": role, "shape": name, **shape_record(init, full, samples)}
                print(json.dumps(row), file=f, flush=True)
                print(which, name, {k: round(row[k], 3) for k in KEYS}, flush=True)
    rows = [json.loads(line) for line in LINES.open()]
    block = lambda rs: {"n_shapes": len(rs), **{k: float(np.mean([r[k] for r in rs])) for k in KEYS}}  # noqa: E731
    role = lambda r: r.get("role", "unseen")  # noqa: E731
    out = {"command": "python experiments/partial_dependence_probe.py",
           "unseen": {"per_set": {w: block([r for r in rows if r["set"] == w and role(r) == "unseen"]) for w in SETS},
                      "pooled": block([r for r in rows if role(r) == "unseen"])},
           "seen": {"per_set": {w: block([r for r in rows if r["set"] == w and role(r) == "seen"]) for w in SETS},
                    "pooled": block([r for r in rows if role(r) == "seen"])}}
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
