"""Regularised: the thirteenth recipe's validation (issue 12)

    bash reports/generalisation/loso_v13.sh cat michael                      # the two trainings (resumable)
    python experiments/recipe_v13.py run --set cat|michael [--shard i/n]     # resumable
    python experiments/recipe_v13.py summary      # -> reports/generalisation/recipe_v13.json

The thirteenth recipe (``loso_v13.sh``) is the eighth with ``model.dropout 0.5`` (DiffusionNet's reference
value) in the DiffusionNet MLPs: the eleventh recipe showed the network fitting its training subjects better
with more training and matching unseen subjects worse, which regularisation is meant to prevent.

Validation (training side only; written and committed before either training started): the models with
cat and with michael held out, eighth recipe (``checkpoints/loso_v8``, committed) against thirteenth
(``runs/loso_v13/ckpt``), on fresh engine partials of procedural subjects no model trained on and no
earlier validation drew: ``synthetic_subjects(61)`` and ``(62)``, 4 a subject, pair seed 9000
(:class:`experiments.recipe_rule.RecipeRule`), and on each training's best validation IoU (its training
subjects' other draws, seed 1000).

Rule: pooled over the two held-out models, the thirteenth recipe's network-alone IoU on the procedural pairs
at least 0.02 above the eighth's, **and** its mean best validation IoU no more than 0.01 below. Only then
are the six other subjects trained with it and the protocol read (a test reading); otherwise the eighth
recipe stays. Per pair: ``recipe_v13_per_pair.jsonl``.
"""
from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.recipe_rule import RecipeRule  # noqa: E402

RULE = RecipeRule("v8", "v13", 9000, (61, 62),
                  "bash reports/generalisation/loso_v13.sh cat michael && python experiments/recipe_v13.py run "
                  "--set cat|michael && ... summary")

if __name__ == "__main__":
    sys.exit(RULE.main(__doc__))
