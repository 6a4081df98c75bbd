# Sourced by the leave-one-subject-out recipe scripts (loso_v2.sh ... loso_v5.sh): one function that
# trains a recipe's model without subject s (unless its checkpoint exists) and evaluates it on s's
# test set (loso_eval.sh). The recipe scripts hold only their overrides and why.
#   loso_run RECIPE SUBJECT [train.py overrides ...]
#   -> runs/RECIPE/ckpt/loso_SUBJECT.ckpt, runs/RECIPE/train/SUBJECT, runs/eval/RECIPE/SUBJECT/...
loso_run() {
  local recipe=$1 s=$2
  shift 2
  local ck=runs/$recipe/ckpt/loso_$s.ckpt
  if [ ! -f "$ck" ]; then
    "${PY:-.venv/bin/python}" train.py --config configs/train/engine.yaml --fold all --no-progress "$@" \
      --data.holdout_subjects "[$s]" \
      --checkpoint.export_dir "runs/$recipe/ckpt" --checkpoint.name "loso_$s.ckpt" --output.dir "runs/$recipe/train/$s"
  fi
  bash reports/generalisation/loso_eval.sh "$recipe" "$ck" "$s"
}
