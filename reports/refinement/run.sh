#!/usr/bin/env bash
# README's refinement table with per-shape records (issue 16): corrupted ground truth refined with
# the current code, the mask rule tuned on training shapes of fold 0 (folds 1, 2; 2 per class), then
# the summary on fold 0's 40 test shapes -> reports/refinement/{summary.json,per_shape.jsonl}.
#   bash reports/refinement/run.sh        # resumable (finished runs are skipped)
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-python}
OUT=${OUT:-runs/refinement}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
$PY experiments/refinement.py corrupt --train-of 0 --per-class 2 --out "$OUT"
$PY experiments/refinement.py corrupt --fold 0 --out "$OUT"
$PY experiments/refinement.py tune --objective min_improvement --grid fine --rule-file rule_min_improvement.json --out "$OUT"
$PY experiments/refinement.py summary --rule-file rule_min_improvement.json --out "$OUT"
