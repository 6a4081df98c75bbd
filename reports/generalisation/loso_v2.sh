#!/usr/bin/env bash
# Leave-one-subject-out with the second recipe (session 4, decided before any of its numbers): WKS input
# (ahead of HKS at every epoch of the design study's procedural validation), twice the engine pairs per
# subject and 3 epochs (validation peaked in the first epochs of every earlier training).
#   bash reports/generalisation/loso_v2.sh cat centaur ...     (resumable; two queues can run side by side)
set -euo pipefail
cd "$(dirname "$0")/../.."
source reports/generalisation/loso_common.sh
for s in "$@"; do
  loso_run loso_v2 "$s" --model.features wks --data.sources.pairs_per_subject 48 --trainer.max_epochs 3
done
