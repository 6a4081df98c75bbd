# Shipped-model candidate engine_v3 (session 26): the protocol's eighth recipe (reports/generalisation/loso_v8.sh,
# chosen in session 24 on training-side validation: fresh procedural subjects and the training subjects' other
# draws) trained on all eight subjects: SHREC'16 CUTS + 72 engine draws a subject (TOSCA poses, the SHREC'16
# null shapes in 20 % of draws, independent stretch up to exp(+-0.15) per axis), 5 epochs, about 3500 steps.
# The shipped model (engine_v1: engine.yaml, 48 draws, 12 epochs, no null shapes) predates that recipe.
#   python train.py --config configs/train/engine_v3.yaml --fold all --resume auto
# Shipped only if it wins session 5's rule (reports/generalisation/ship.py, fixed before this candidate existed):
# the higher mean default-pipeline IoU over validate.py --v2's three training-side sets (procedural subjects,
# the real subjects' TOSCA poses seed 1000, the null shapes seed 3000), both models scored in the same run
# (python reports/generalisation/validate.py --v2 --out reports/generalisation/validation_v3.json ...).
data:
  dataset: sources
  prescale: true
  sources:
    shrec16: ../shared/data/shrec16
    tosca: ../shared/data/tosca/tosca_hires_76.tar.xz
    "null": ../shared/data/shrec16/null
    stretch: 0.15
    pairs_per_subject: 72
    validation_pairs_per_subject: 4
    partiality: {n_vertices: [400, 3000], noise: 0.1}
optim:
  warmup_epochs: 1
trainer:
  max_epochs: 5
  check_val_every_n_epoch: 1
checkpoint:
  name: engine_v3.ckpt
output:
  dir: runs/train-engine-v3
