"""A new leave-one-subject-out recipe against the committed one, on the training side only (issue 12).

The validation every recipe change since the eighth passes before the protocol is read: the models with
cat and with michael held out, the committed recipe's (``checkpoints/loso_<old>/``) against the new one's
(``runs/loso_<new>/ckpt/``), on

* fresh engine partials of procedural subjects no model trained on (``synthetic_subjects(seed)`` for
  each of ``procedural``, 4 a subject, all kinds, the validation sets' partiality settings, pair seed
  ``pair_seed``; never drawn before): the network's mask at threshold 0.5 and the expected-IoU mask,
  area-weighted IoU;
* each training's own validation curve (engine draws of its training subjects, seed 1000): best IoU.

Rule: pooled over the two held-out models, the new recipe's network-alone IoU on the procedural pairs at
least ``gain`` above the old one's, **and** its mean best validation IoU no more than ``val_loss`` below.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from experiments.pair_sets import kind_of
from experiments.records import run_pairs, run_summary_main

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "reports" / "generalisation"
SETS = ("cat", "michael")


@dataclass(frozen=True)
class RecipeRule:
    """``old`` / ``new``: recipe names (``v8`` reads ``checkpoints/loso_v8`` or ``runs/loso_v8``)."""

    old: str
    new: str
    pair_seed: int
    procedural: tuple
    command: str
    gain: float = 0.02
    val_loss: float = 0.01
    per_subject: int = 4

    @property
    def lines(self) -> Path:
        return OUT / f"recipe_{self.new}_per_pair.jsonl"

    @property
    def summary_path(self) -> Path:
        return OUT / f"recipe_{self.new}.json"

    @property
    def keys(self) -> tuple:
        o, n = self.old, self.new
        return (o, n, f"{o}_expected_iou", f"{n}_expected_iou", "all_ones", "random_region")

    def models(self, subject: str) -> dict:
        """recipe -> checkpoint of the model with ``subject`` held out."""
        return {self.old: REPO / "checkpoints" / f"loso_{self.old}" / f"loso_{subject}.ckpt",
                self.new: REPO / "runs" / f"loso_{self.new}" / "ckpt" / f"loso_{subject}.ckpt"}

    def items(self, which: str):
        from experiments.pair_sets import fresh_engine_pairs

        for seed in self.procedural:
            for s in fresh_engine_pairs(True, self.pair_seed, seed, self.per_subject, 0):
                yield s, which

    def record(self, which: str, s, subject) -> dict:
        from experiments.pair_sets import initializer
        from mmpartial.graph import expected_iou_cut
        from mmpartial.operators import lumped_mass
        from mmpartial.scores import iou, trivial_baselines

        mass = lumped_mass(s.full.V, s.full.F)
        row = {"set": which, "name": s.name, "kind": kind_of(s.name)}
        for recipe, ckpt in self.models(subject).items():
            if not ckpt.is_file():
                raise SystemExit(f"{ckpt}: no such model (bash reports/generalisation/loso_{recipe}.sh {subject})")
            r = initializer(ckpt).predict(s.partial, s.full)
            row[recipe] = iou(r.prob_full >= 0.5, s.gt_full, mass)
            row[f"{recipe}_expected_iou"] = iou(expected_iou_cut(r.prob_full, mass), s.gt_full, mass)
        b = trivial_baselines(s, mass=mass, n_draws=5)
        row["all_ones"], row["random_region"] = b["all_ones_iou"], b["random_region_iou"]
        return row

    def run(self, which: str, spec: str) -> None:
        o, n = self.old, self.new
        run_pairs(self.lines, which, self.items(which), self.record, spec,
                  lambda r: (f"{o} {r[o]:.3f}", f"{n} {r[n]:.3f}"))

    def block(self, rows: list) -> dict:
        return {"n": len(rows), **{k: float(np.mean([r[k] for r in rows])) if rows else None for k in self.keys}}

    def best_validation(self, subject: str) -> dict:
        """recipe -> best validation IoU of its training (the old: its committed manifest; the new: its
        training report, when it has ended)."""
        manifest = json.loads((REPO / "checkpoints" / f"loso_{self.old}" / "MANIFEST.json").read_text())
        out = {self.old: manifest[subject]["best_val_iou"]}
        report = REPO / "runs" / f"loso_{self.new}" / "train" / subject / "foldall" / "report.json"
        if report.is_file():
            out[self.new] = json.loads(report.read_text())["best_val_iou"]
        return out

    def summary(self) -> dict:
        rows = [json.loads(line) for line in self.lines.open()] if self.lines.is_file() else []
        o, n = self.old, self.new
        out = {"command": self.command,
               "per_set": {s: self.block([r for r in rows if r["set"] == s]) for s in SETS},
               "per_kind": {k: self.block([r for r in rows if r["kind"] == k]) for k in sorted({r["kind"] for r in rows})},
               "pooled": self.block(rows), "best_validation": {s: self.best_validation(s) for s in SETS}}
        val, full = out["best_validation"], 6 * self.per_subject * len(self.procedural)
        if all(len(b) == 2 for b in val.values()) and all(out["per_set"][s]["n"] == full for s in SETS):
            pooled = out["pooled"]
            vo, vn = (float(np.mean([val[s][r] for s in SETS])) for r in (o, n))
            out["rule"] = {f"procedural: {n} >= {o} + {self.gain}": pooled[n] >= pooled[o] + self.gain,
                           f"best validation: {n} >= {o} - {self.val_loss}": vn >= vo - self.val_loss}
            out["mean_best_validation"] = {o: vo, n: vn}
            out["passed"] = all(out["rule"].values())
        self.summary_path.write_text(json.dumps(out, indent=1) + "\n")
        return out

    def main(self, doc: str) -> int:
        return run_summary_main(doc, self.run, self.summary, sets=SETS)
