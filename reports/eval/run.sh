#!/usr/bin/env bash
# The paper's experiments on SHREC'16 CUTS (issue 8), then one report under reports/eval/.
#   bash reports/eval/run.sh                 # all 120 shapes, 3 folds (many CPU hours on 2 cores)
#   SUBSET=1 bash reports/eval/run.sh        # at most SUBSET shapes per class and fold (a labelled subset)
#   JOBS=4 bash reports/eval/run.sh          # shapes in parallel processes
# Needs checkpoints/fold{0,1,2}.ckpt (train.py). Results: runs/eval/<setting>/, report: reports/eval/<label>/.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-python}
JOBS=${JOBS:-1}
SUBSET=${SUBSET:-}
REPORT=${REPORT:-reports/eval}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
common=(--config configs/eval/default.yaml --fold all --jobs "$JOBS" --no-progress)
if [ -n "$SUBSET" ]; then common+=(--limit_per_class "$SUBSET"); fi
tag=${SUBSET:+-subset$SUBSET}
dirs=(); labels=()
run() {  # label, then eval.py arguments
  local label=$1; shift
  local out="runs/eval/paper$tag/$label"
  $PY eval.py "${common[@]}" --out "$out" "$@"
  dirs+=("$out"); labels+=("$label")
}
run network-alone          --init learned --refine off          # 1
run learned-dual           --init learned --refine dual         # 2 (paper 0.705)
run multistart-dual        --init multistart --refine dual      # 3 (paper about 0.75; 20 + 20 eigenvalues)
run multistart-lbo         --init multistart --refine lbo       #   (paper 0.71; 40 LBO)
run multistart-si          --init multistart --refine si        #   (paper 0.70; 40 SI)
for p in 50 25 10; do                                          # 4 density (paper Fig. 8): % of vertices
  run "learned-dual-dec$p" --init learned --refine dual --decimate "0.$p"
done
run learned-lbo            --init learned --refine lbo          # 5 refinement comparison (single-metric
run learned-si             --init learned --refine si           #   refinements of the same network masks)
$PY eval.py --collect "${dirs[@]}" --labels "${labels[@]}" --out "$REPORT$tag"
