# The zero-shot recipe (issue 12): SHREC'16 CUTS + partiality-engine pairs from every TOSCA pose;
# scale normalised before decimation; validation on engine pairs of the training subjects drawn with
# another seed (never a test shape).
#   shipped model:        python train.py --config configs/train/engine.yaml --fold all
#   leave-one-subject-out: ... --fold all --data.holdout_subjects [cat] --checkpoint.name loso_cat.ckpt
#   CUTS folds:           ... --fold K  (test = CUTS fold K; validation = engine pairs)
# This file holds only what differs from the defaults (mmpartial/models/train_settings.py); every
# value in effect: python train.py --config configs/train/engine.yaml --print-config
# The SHREC'16 null shapes are NOT engine sources here (data.sources.null is None, the default): the
# file before the typed settings wrote them as a bare `null:` key, which YAML reads as no name, so the
# old loader never saw them and the shipped model (mmpartial/models/shipped) was trained without them.
# Kept so, for the same training set; to add them: --data.sources.null ../shared/data/shrec16/null.
data:
  dataset: sources
  prescale: true            # unit full area before decimation (decimation is not scale-equivariant)
  sources:
    shrec16: ../shared/data/shrec16
    tosca: ../shared/data/tosca/tosca_hires_76.tar.xz
    pairs_per_subject: 32
    validation_pairs_per_subject: 4
    partiality: {n_vertices: [400, 3000], noise: 0.1}
optim:
  warmup_epochs: 1
trainer:
  max_epochs: 8
  check_val_every_n_epoch: 1
checkpoint:
  name: engine.ckpt
output:
  dir: runs/train-engine
