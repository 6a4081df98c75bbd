"""New engine draws every epoch at the same training budget: the ninth recipe's validation (issue 12)

    bash reports/generalisation/loso_v9.sh cat michael                       # the two trainings (resumable)
    python experiments/recipe_v9.py run --set cat|michael [--shard i/n]      # resumable
    python experiments/recipe_v9.py summary       # -> reports/generalisation/recipe_v9.json

The eighth recipe (72 draws a subject, each seen in all 5 epochs) beat the fifth (24 draws, 12 epochs) on
procedural subjects by +0.037 at the same budget, and session 24's probe showed the network memorising
the draws it sees. The ninth (``loso_v9.sh``, ``data.sources.redraw``) keeps the eighth's budget and
settings and draws 72 new pairs a subject every epoch: 360 distinct draws a subject, none seen twice
(epoch 0 is the eighth's).

Validation (training side only; written and committed before either training started): the models with
cat and with michael held out, eighth recipe (``checkpoints/loso_v8``, committed) against ninth
(``runs/loso_v9/ckpt``), on fresh engine partials of procedural subjects no model trained on and no
earlier validation drew: ``synthetic_subjects(51)`` and ``(52)``, 4 a subject, pair seed 8500
(:class:`experiments.recipe_rule.RecipeRule`), and on each training's best validation IoU.

Rule: pooled over the two held-out models, the ninth recipe's network-alone IoU on the procedural pairs
at least 0.02 above the eighth's, **and** its mean best validation IoU no more than 0.01 below. Only then
are the six other subjects trained with it and the protocol read (a test reading); otherwise the eighth
recipe stays. Per pair: ``recipe_v9_per_pair.jsonl``.
"""
from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from experiments.recipe_rule import RecipeRule  # noqa: E402

RULE = RecipeRule("v8", "v9", 8500, (51, 52),
                  "bash reports/generalisation/loso_v9.sh cat michael && python experiments/recipe_v9.py run "
                  "--set cat|michael && ... summary")

if __name__ == "__main__":
    sys.exit(RULE.main(__doc__))
