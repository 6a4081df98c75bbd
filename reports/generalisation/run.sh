#!/usr/bin/env bash
# Every command behind reports/generalisation/ and README's out-of-distribution tables, in order.
# Resumable: trainings with a checkpoint and evaluations with records are skipped.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
SUBJECTS="cat centaur david dog horse michael victoria wolf"
# 1. the shipped recipe (about 40 min on this machine at load 3-5)
[ -f checkpoints/engine.ckpt ] || $PY train.py --config configs/train/engine.yaml --fold all --no-progress \
  --data.sources.pairs_per_subject 48 --trainer.max_epochs 12
# 2. training-side validation of the candidates, then the default model
$PY reports/generalisation/validate.py old_all=checkpoints/all.ckpt engine_v1=checkpoints/engine.ckpt
$PY reports/generalisation/ship.py engine_v1
# 3. leave-one-subject-out: test sets (seed 7), 8 trainings, network alone / ZoomOut
bash reports/generalisation/loso.sh $SUBJECTS
for s in $SUBJECTS; do
  # the default pipeline's refinement on the held-out model's masks
  $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init learned --refine dual \
    --checkpoint runs/loso/ckpt/loso_$s.ckpt --name loso_$s --out runs/eval/loso/$s/learned-dual --progress false
  # references on the same pairs: the previous shipped model and the new one (not leave-one-out)
  $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init learned --refine off \
    --checkpoint checkpoints/all.ckpt --name old_$s --out runs/eval/ood-old/$s/learned-off --progress false
  $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init learned --refine off \
    --checkpoint mmpartial/models/shipped/default.ckpt --name shipped_$s --out runs/eval/ood-shipped/$s/learned-off \
    --progress false
done
# 3b. the mask rule and the default pipeline, chosen on training-side validation (issue 12, session 4):
# network probabilities + ZoomOut masks of the LOSO models on validation pairs (no held-out subject)
# and on their test sets, the rule study, the refinement study, then the chosen pipeline on the test sets
$PY reports/generalisation/dump_predictions.py test
$PY reports/generalisation/dump_predictions.py validation --subjects cat,centaur,david  # the models the study used
$PY reports/generalisation/mask_rules.py
$PY reports/generalisation/refine_choice.py --models cat,david --per-model 20
for s in $SUBJECTS; do
  $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init learned --refine off --mask_rule expected_iou \
    --checkpoint runs/loso/ckpt/loso_$s.ckpt --name loso_$s --out runs/eval/loso/$s/learned-off-eiou --progress false
  $PY eval.py --config configs/eval/pairs.yaml --root runs/ood/$s --init learned --refine zoomout \
    --mask_rule expected_iou --union true --checkpoint runs/loso/ckpt/loso_$s.ckpt --name loso_$s \
    --out runs/eval/loso/$s/learned-zoomout-eiou-union --progress false
done
# 3c. the second leave-one-subject-out recipe (WKS, 48 pairs, 3 epochs), its network and default pipeline
bash reports/generalisation/loso_v2.sh $SUBJECTS
# 4. the synthetic benchmark with the default model (network alone and + ZoomOut)
for refine in off zoomout; do
  # make_benchmark(seed=0) with its defaults: 3 classes x 2 poses x 2 partials, 2000 vertices
  $PY eval.py --config configs/eval/synthetic.yaml --init learned --refine $refine \
    --synthetic "{seed: 0, n_classes: 3, poses_per_class: 2, partials_per_pose: 2, n_vertices: 2000}" \
    --baselines.n_draws 10 --checkpoint mmpartial/models/shipped/default.ckpt \
    --out runs/eval/synthetic-default/learned-$refine --progress false
done
mkdir -p reports/generalisation/synthetic
# the default pipeline (dual refinement with configs/refine/default.yaml, not synthetic.yaml's quick settings)
$PY eval.py --config configs/eval/synthetic.yaml --init learned --refine dual \
  --synthetic "{seed: 0, n_classes: 3, poses_per_class: 2, partials_per_pose: 2, n_vertices: 2000}" \
  --baselines.n_draws 10 --checkpoint mmpartial/models/shipped/default.ckpt --refine_settings "{}" \
  --out runs/eval/synthetic-default/learned-dual --progress false
# the default pipeline (expected-IoU mask + ZoomOut + union)
$PY eval.py --config configs/eval/synthetic.yaml --init learned --refine zoomout --mask_rule expected_iou --union true \
  --synthetic "{seed: 0, n_classes: 3, poses_per_class: 2, partials_per_pose: 2, n_vertices: 2000}" \
  --baselines.n_draws 10 --checkpoint mmpartial/models/shipped/default.ckpt \
  --out runs/eval/synthetic-default/learned-default --progress false
$PY eval.py --collect runs/eval/synthetic-default/learned-off runs/eval/synthetic-default/learned-zoomout \
  runs/eval/synthetic-default/learned-dual runs/eval/synthetic-default/learned-default \
  --labels network zoomout dual default --out reports/generalisation/synthetic
# 4b. session 5: the second shipped recipe (null shapes + stretch 0.15; configs/train/engine_v2.yaml), the
# session-5 validation (procedural, TOSCA-pose and null-shape sets, default pipeline's IoU) and the ship rule,
# which kept engine_v1; the third leave-one-subject-out recipe; the cost-selection study
[ -f checkpoints/engine_v2.ckpt ] || { $PY train.py --config configs/train/engine_v2.yaml --fold all --no-progress \
  && cp runs/engine_v2/engine_v2.ckpt checkpoints/engine_v2.ckpt; }
$PY reports/generalisation/validate.py --v2 --out reports/generalisation/validation_v2.json \
  engine_v1=checkpoints/engine.ckpt engine_v2=checkpoints/engine_v2.ckpt
$PY reports/generalisation/ship.py engine_v2 --validation reports/generalisation/validation_v2.json \
  || echo "engine_v2 not shipped (not the best by validation)"
bash reports/generalisation/loso_v3.sh $SUBJECTS
$PY reports/generalisation/select_by_cost.py validation
$PY reports/generalisation/select_by_cost.py summary
# 5. tables
$PY reports/generalisation/collect.py
$PY reports/generalisation/pictures.py
# the protocol with the committed leave-one-subject-out models (session 21: checkpoints/loso_v5/, no training)
bash reports/generalisation/loso_committed.sh
$PY reports/generalisation/loso_committed.py
bash reports/demo/run.sh
$PY reports/tables.py
# per-shape records of the synthetic benchmark beside its summary
$PY - <<'PY'
import glob, json
rows = []
for setting, name in (("off", "network"), ("zoomout", "zoomout"), ("dual", "dual"), ("default", "default")):
    for f in sorted(glob.glob(f"runs/eval/synthetic-default/learned-{setting}/per_shape/*.json")):
        r = json.load(open(f))
        rows.append(json.dumps({"setting": name, **{k: r.get(k) for k in ("name", "cls", "iou", "init_iou", "precision",
                     "recall", "all_ones_iou", "random_region_iou", "total_s", "model")}}))
open("reports/generalisation/synthetic/per_shape.jsonl", "w").write("\n".join(rows) + "\n")
PY
