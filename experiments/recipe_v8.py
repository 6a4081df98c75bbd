"""Three times the distinct engine pairs at the same training budget: the eighth recipe's validation (issue 12)

    bash reports/generalisation/loso_v8.sh cat michael                       # the two trainings (resumable)
    python experiments/recipe_v8.py run --set cat|michael [--shard i/n]      # resumable
    python experiments/recipe_v8.py summary       # -> reports/generalisation/recipe_v8.json

Session 24's over-fitting probe: the overlap network trained on 8 engine pairs (2 subjects) fits them (0.91
IoU, all-ones 0.51) while other draws of the same subjects stay at its first epoch's level; the
leave-one-subject-out models of the fifth recipe (24 draws a subject, 12 epochs) score their own training
pairs barely above all-ones (``train_fit.json``). The eighth recipe (``loso_v8.sh``) keeps the fifth's
budget (about 3000 optimiser steps) and draws three times the pairs (72 a subject, 5 epochs).

Validation (training side only; written before either training ended): the leave-one-subject-out models
with cat and with michael held out, fifth recipe (``checkpoints/loso_v5``, committed) against eighth
(``runs/loso_v8/ckpt``), on

* fresh engine partials of procedural subjects no model trained on: ``synthetic_subjects(49)`` and
  ``(50)``, 4 a subject (all kinds, the validation sets' partiality settings, pair seed 8400; never drawn
  before): the network's mask at threshold 0.5 and the expected-IoU mask, area-weighted IoU;
* each training's own validation curve (engine draws of its training subjects, seed 1000): best IoU.

Rule: pooled over the two held-out models, the eighth recipe's network-alone IoU on the procedural pairs
at least ``GAIN`` (0.02) above the fifth's, **and** its mean best validation IoU no more than 0.01 below
the fifth's. Only then are the six other subjects trained with it and the protocol read (a test reading);
otherwise the fifth recipe stays. Per pair: ``recipe_v8_per_pair.jsonl``. (Since session 25 the
comparison itself is :class:`experiments.recipe_rule.RecipeRule`; outputs unchanged.)
"""
from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.recipe_rule import RecipeRule  # noqa: E402

RULE = RecipeRule("v5", "v8", 8400, (49, 50),
                  "bash reports/generalisation/loso_v8.sh cat michael && python experiments/recipe_v8.py run "
                  "--set cat|michael && ... summary")

if __name__ == "__main__":
    sys.exit(RULE.main(__doc__))
