"""Three times the learning rate at the eighth recipe's budget: the tenth recipe's validation (issue 12)

    bash reports/generalisation/loso_v10.sh cat michael                      # the two trainings (resumable)
    python experiments/recipe_v10.py run --set cat|michael [--shard i/n]     # resumable
    python experiments/recipe_v10.py summary      # -> reports/generalisation/recipe_v10.json

The eighth recipe's and the ninth's trainings still lower their training and validation losses steeply
at their last epoch, and the ninth (new draws every epoch) did not beat the eighth at the same budget
(``recipe_v9.json``): the optimiser's budget binds, not memorisation. The tenth (``loso_v10.sh``) is the
eighth with ``optim.lr`` 3e-3 instead of 1e-3 (same draws, epochs, warm-up and cosine decay).

Validation (training side only; written and committed before either training started): the models with
cat and with michael held out, eighth recipe (``checkpoints/loso_v8``, committed) against tenth
(``runs/loso_v10/ckpt``), on fresh engine partials of procedural subjects no model trained on and no
earlier validation drew: ``synthetic_subjects(53)`` and ``(54)``, 4 a subject, pair seed 8600
(:class:`experiments.recipe_rule.RecipeRule`), and on each training's best validation IoU.

Rule: pooled over the two held-out models, the tenth recipe's network-alone IoU on the procedural pairs
at least 0.02 above the eighth's, **and** its mean best validation IoU no more than 0.01 below. Only then
are the six other subjects trained with it and the protocol read (a test reading); otherwise the eighth
recipe stays. Per pair: ``recipe_v10_per_pair.jsonl``.
"""
from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.recipe_rule import RecipeRule  # noqa: E402

RULE = RecipeRule("v8", "v10", 8600, (53, 54),
                  "bash reports/generalisation/loso_v10.sh cat michael && python experiments/recipe_v10.py run "
                  "--set cat|michael && ... summary")

if __name__ == "__main__":
    sys.exit(RULE.main(__doc__))
