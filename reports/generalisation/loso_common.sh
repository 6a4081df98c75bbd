# Sourced by the leave-one-subject-out recipe scripts (loso_v2.sh ... loso_v5.sh, loso_v12.sh): a function
# that trains a recipe's model without subject s (unless its checkpoint exists; resumable), and one that
# also evaluates it on s's test set (loso_eval.sh; since session 24 a recipe trains only, and its test set
# is read after its training-side rule passed). The recipe scripts hold only their overrides and why.
#   loso_train RECIPE SUBJECT [train.py overrides ...]   -> runs/RECIPE/ckpt/loso_SUBJECT.ckpt, runs/RECIPE/train/SUBJECT
#   loso_run RECIPE SUBJECT [train.py overrides ...]     -> the same, then runs/eval/RECIPE/SUBJECT/...
loso_train() {
  local recipe=$1 s=$2
  shift 2
  [ -f "runs/$recipe/ckpt/loso_$s.ckpt" ] && return 0
  "${PY:-.venv/bin/python}" train.py --config configs/train/engine.yaml --fold all --no-progress --resume auto "$@" \
    --data.holdout_subjects "[$s]" \
    --checkpoint.export_dir "runs/$recipe/ckpt" --checkpoint.name "loso_$s.ckpt" --output.dir "runs/$recipe/train/$s"
}
loso_run() {
  loso_train "$@"
  bash reports/generalisation/loso_eval.sh "$1" "runs/$1/ckpt/loso_$2.ckpt" "$2"
}
