#!/usr/bin/env bash
# Design study (issue 12, "decide by measurement"): variants of the engine recipe trained alike
# (5 epochs, 24 engine pairs per subject + CUTS, all 8 subjects) and compared on *procedural*
# validation subjects (data.sources.validation: synthetic, seed 1): no real subject's test draw is
# ever used to choose. Usage: bash reports/generalisation/design.sh NAME "OVERRIDES" [NAME "OVERRIDES" ...]
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
while [ $# -ge 2 ]; do
  name=$1; over=$2; shift 2
  [ -f runs/design/$name/foldall/report.json ] && continue
  # shellcheck disable=SC2086
  $PY train.py --config configs/train/engine.yaml --fold all --no-progress \
    --data.sources.validation synthetic --data.sources.validation_pairs_per_subject 8 \
    --data.sources.pairs_per_subject 24 --trainer.max_epochs 5 \
    --checkpoint.export_dir runs/design/ckpt --checkpoint.name $name.ckpt --output.dir runs/design/$name $over
done
