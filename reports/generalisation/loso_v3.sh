#!/usr/bin/env bash
# Leave-one-subject-out with the third recipe (session 5; configs/train/engine_v2.yaml's two changes,
# decided before any of its numbers): the SHREC'16 null shapes as engine sources (the first recipe
# meant to have them) and `stretch 0.15` (each shape of a training pair stretched independently along
# random axes, so partial and full differ in proportions as two subjects do). Everything else as the
# first recipe (loso.sh: 5 epochs, 24 pairs per subject), so the comparison is of those two changes.
#   bash reports/generalisation/loso_v3.sh cat centaur ...     (resumable; two queues can run side by side)
set -euo pipefail
cd "$(dirname "$0")/../.."
source reports/generalisation/loso_common.sh
for s in "$@"; do
  loso_run loso_v3 "$s" --data.sources.null ../shared/data/shrec16/null --data.sources.stretch 0.15 \
    --data.sources.pairs_per_subject 24 --trainer.max_epochs 5
done
