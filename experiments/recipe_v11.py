"""Twice the budget, each draw seen twice: the eleventh recipe's validation (issue 12)

    bash reports/generalisation/loso_v11.sh cat michael                      # the two trainings (resumable)
    python experiments/recipe_v11.py run --set cat|michael [--shard i/n]     # resumable
    python experiments/recipe_v11.py summary      # -> reports/generalisation/recipe_v11.json

The eighth recipe's and the ninth's trainings still lower their training and validation losses steeply
at their last epoch: at about 3000 steps the network is under-trained, and new draws every epoch at the
same budget did not help (``recipe_v9.json``). The eleventh (``loso_v11.sh``) is the ninth trained for 10
epochs instead of 5 (6090 steps), cycling through its five blocks of draws (``data.sources.redraw_cycle``),
so that each of 360 draws a subject is seen twice (the eighth's 72 would be seen ten times).

Validation (training side only; written and committed before either training started): the models with
cat and with michael held out, eighth recipe (``checkpoints/loso_v8``, committed) against eleventh
(``runs/loso_v11/ckpt``), on fresh engine partials of procedural subjects no model trained on and no
earlier validation drew: ``synthetic_subjects(55)`` and ``(56)``, 4 a subject, pair seed 8700
(:class:`experiments.recipe_rule.RecipeRule`), and on each training's best validation IoU.

Rule: pooled over the two held-out models, the eleventh recipe's network-alone IoU on the procedural pairs
at least 0.02 above the eighth's, **and** its mean best validation IoU no more than 0.01 below. Only then
are the six other subjects trained with it and the protocol read (a test reading); otherwise the eighth
recipe stays. Per pair: ``recipe_v11_per_pair.jsonl``.
"""
from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.recipe_rule import RecipeRule  # noqa: E402

RULE = RecipeRule("v8", "v11", 8700, (55, 56),
                  "bash reports/generalisation/loso_v11.sh cat michael && python experiments/recipe_v11.py run "
                  "--set cat|michael && ... summary")

if __name__ == "__main__":
    sys.exit(RULE.main(__doc__))
