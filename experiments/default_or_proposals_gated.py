"""The axiomatic search's region where it fits tightly and better than the network's, confirmed on fresh pairs.

    python experiments/default_or_proposals_gated.py run --set procedural7|real3|clean4 [--shard i/n]   # resumable
    python experiments/default_or_proposals_gated.py summary   # -> reports/eval/nested/default_or_proposals_gated.json

``default_or_proposals.py`` (100 fresh pairs) let the rigid fit choose between the default pipeline's
region and the axiomatic search's: +0.017 overall, where it needed +0.02, and -0.024 on real TOSCA
poses, where both fits are loose (a partial in another pose fits no region closely) and the choice is
a coin toss. Where the search's region fits tightly it was right far more often. So the rule here:

* ``gated``: the search's region if its fit score is below the default region's **and** at most
  ``tau``; else the default pipeline's region (a pair the view step places: its region).

``tau`` is chosen on the 100 records of ``default_or_proposals_per_pair.jsonl`` (the choosing set) as
the grid value ``TAUS`` of highest mean IoU there (ties: the smaller), before any pair below is drawn.
Confirmation on 100 fresh training-side pairs, never drawn before, of the same kinds and models as the
choosing set: ``procedural7`` (``synthetic_subjects(7)``, 6 a subject, seed 2800), ``real3`` (the real
TOSCA subjects, 4 a subject, seed 2800), ``clean4`` (32 null-shape cuts, seed 2300). The rule, written
before any of them ran: ``gated`` becomes the default pipeline's final step if on the confirmation
pairs its mean is at least ``GAIN`` above the default's and it is at most ``LOSS`` below it on each set.
Per pair: ``default_or_proposals_gated_per_pair.jsonl`` (the same record as the choosing set's).
"""
from __future__ import annotations

import functools
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments import default_or_proposals as dop  # noqa: E402
from experiments.records import choose_on_grid, run_summary_main  # noqa: E402

OUT = REPO / "reports" / "eval" / "nested"
LINES = OUT / "default_or_proposals_gated_per_pair.jsonl"
SUMMARY = OUT / "default_or_proposals_gated.json"
SETS = ("procedural7", "real3", "clean4")
SEED, PROCEDURAL_SEED, CLEAN_SEED = 2800, 7, 2300
TAUS = (0.06, 0.07, 0.08, 0.09, 0.10, 0.11, 0.12, 0.14, 0.16, 0.20, float("inf"))
GAIN, LOSS = 0.01, 0.005


def takes_proposals(row: dict, tau: float) -> bool:
    """Whether the ``gated`` rule keeps the search's region for the record ``row``."""
    f = row["fit"]
    return row["placed"] is None and f["proposals"] < f["default"] and f["proposals"] <= tau


def gated(row: dict, tau: float) -> float:
    """The IoU the ``gated`` rule keeps for the record ``row``."""
    return row["proposals"] if takes_proposals(row, tau) else row["default"]


def choose_tau(rows: list) -> tuple[float, dict]:
    """(tau of highest mean gated IoU over ``rows``, ties to the smaller; the mean for each grid value)."""
    return choose_on_grid(TAUS, rows, gated)


def run(which: str, spec: str) -> None:
    pairs = functools.partial(dop.items, seed=SEED, procedural_seed=PROCEDURAL_SEED, clean_seed=CLEAN_SEED)
    dop.run(which, spec, lines=LINES, pairs=pairs)


def block(rows: list, tau: float) -> dict:
    return {**dop.block(rows), "gated": float(np.mean([gated(r, tau) for r in rows])),
            "gated_takes_proposals": sum(takes_proposals(r, tau) for r in rows)}


def summary() -> dict:
    choosing = [json.loads(line) for line in dop.LINES.open()]
    tau, means = choose_tau(choosing)
    out = {"command": "python experiments/default_or_proposals_gated.py run --set procedural7|real3|clean4 && ... summary",
           "tau": tau, "choosing_set": {"n": len(choosing), "by_tau": {str(t): m for t, m in means.items()},
                                        "default": float(np.mean([r["default"] for r in choosing]))},
           "rule": {"gain_over_all": GAIN, "loss_per_set": LOSS}}
    rows = [json.loads(line) for line in LINES.open()] if LINES.is_file() else []
    out.update(dop.tables(rows, SETS, functools.partial(block, tau=tau), "gated", GAIN, LOSS))
    SUMMARY.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    raise SystemExit(run_summary_main(__doc__, run, summary, sets=SETS))
