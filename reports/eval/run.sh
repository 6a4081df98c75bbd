#!/usr/bin/env bash
# The paper's experiments on SHREC'16 CUTS (issue 8), then the reports under reports/eval/.
#   bash reports/eval/run.sh                 # all 120 shapes, 3 folds (about 2 h on this 2-core machine)
#   SUBSET=1 bash reports/eval/run.sh        # at most SUBSET shapes per class and fold (a labelled subset)
#   SHARDS=2 bash reports/eval/run.sh        # each setting as SHARDS processes (--shard i/n), then merged
# Needs checkpoints/fold{0,1,2}.ckpt. Results: runs/eval/paper<tag>/<setting>/; reports: reports/eval<tag>/
# (summary.json, cumulative_iou.png, <setting>/per_class.md) and reports/eval<tag>/density/.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-python}
SHARDS=${SHARDS:-2}
SUBSET=${SUBSET:-}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
common=(--config configs/eval/default.yaml --fold all --no-progress)
if [ -n "$SUBSET" ]; then common+=(--limit_per_class "$SUBSET"); fi
tag=${SUBSET:+-subset$SUBSET}
runs=runs/eval/paper$tag
run() {  # setting name, then eval.py arguments
  local out="$runs/$1"; shift
  for ((i = 0; i < SHARDS; i++)); do $PY eval.py "${common[@]}" --out "$out" --shard "$i/$SHARDS" "$@" & done
  wait
  $PY eval.py --merge "$out" --out "$out" > /dev/null
}
run network-alone      --init learned --refine off           # 1
run learned-dual       --init learned --refine dual          # 2 (paper 0.705)
run learned-zoomout    --init learned --refine zoomout       # 5 standard refinement: network features + ZoomOut
run multistart-dual    --init multistart --refine dual       # 3 (paper about 0.75; 20 + 20 eigenvalues)
run multistart-lbo     --init multistart --refine lbo        #   (paper 0.71; 40 LBO)
run multistart-si      --init multistart --refine si         #   (paper 0.70; 40 SI)
run multistart-dual-wide --init multistart --refine dual --refine_settings.screen_iter 10 --refine_settings.n_keep 6  # 3' wider search
for p in 50 25 10; do                                       # 4 density (paper Fig. 8): % of vertices kept
  run "network-alone-dec$p"   --init learned --refine off     --decimate "0.$p"
  run "learned-dual-dec$p"    --init learned --refine dual    --decimate "0.$p"
  run "learned-zoomout-dec$p" --init learned --refine zoomout --decimate "0.$p"
done
main=(network-alone learned-dual learned-zoomout multistart-dual multistart-lbo multistart-si multistart-dual-wide)
$PY eval.py --collect "${main[@]/#/$runs/}" --labels "${main[@]}" --out "reports/eval$tag" \
    --panels network-alone,learned-dual,learned-zoomout multistart-dual,multistart-lbo,multistart-si,multistart-dual-wide
dens=(); panels=()
for s in network-alone learned-zoomout learned-dual; do
  dens+=("$s" "$s-dec50" "$s-dec25" "$s-dec10")
  panels+=("$s,$s-dec50,$s-dec25,$s-dec10")
done
$PY eval.py --collect "${dens[@]/#/$runs/}" --labels "${dens[@]}" --panels "${panels[@]}" --out "reports/eval$tag/density"
