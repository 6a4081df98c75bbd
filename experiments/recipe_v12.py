"""Every draw a slightly different subject: the twelfth recipe's validation (issue 12)

    bash reports/generalisation/loso_v12.sh cat michael                      # the two trainings (resumable)
    python experiments/recipe_v12.py run --set cat|michael [--shard i/n]     # resumable
    python experiments/recipe_v12.py summary      # -> reports/generalisation/recipe_v12.json

The twelfth recipe (``loso_v12.sh``) is the eighth with ``data.sources.warp 0.3``: each training draw's
partial source and full shape moved independently by a smooth random warp of space
(:func:`mmpartial.data.sources.warped`), so the two shapes of a pair differ part by part as two subjects
do and no two draws of a subject have the same geometry.

Validation (training side only; written and committed before either training started): the models with
cat and with michael held out, eighth recipe (``checkpoints/loso_v8``, committed) against twelfth
(``runs/loso_v12/ckpt``), on fresh engine partials of procedural subjects no model trained on and no
earlier validation drew: ``synthetic_subjects(59)`` and ``(60)``, 4 a subject, pair seed 8900
(:class:`experiments.recipe_rule.RecipeRule`), and on each training's best validation IoU (its training
subjects' unwarped draws, seed 1000).

Rule: pooled over the two held-out models, the twelfth recipe's network-alone IoU on the procedural pairs
at least 0.02 above the eighth's, **and** its mean best validation IoU no more than 0.01 below. Only then
are the six other subjects trained with it and the protocol read (a test reading); otherwise the eighth
recipe stays. Per pair: ``recipe_v12_per_pair.jsonl``.
"""
from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.recipe_rule import RecipeRule  # noqa: E402

RULE = RecipeRule("v8", "v12", 8900, (59, 60),
                  "bash reports/generalisation/loso_v12.sh cat michael && python experiments/recipe_v12.py run "
                  "--set cat|michael && ... summary")

if __name__ == "__main__":
    sys.exit(RULE.main(__doc__))
