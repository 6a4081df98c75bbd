# Nested-protocol training config (issue 16): default.yaml with the checkpoint chosen on a validation
# set drawn from the training side only: engine plane cuts (seed 2000, 4 per class) of the 8 SHREC'16
# null shapes, which are the full shapes of every fold's training set anyway. No CUTS partial of any
# fold is a validation sample, so the test fold K is touched only by the final score.
#   python train.py --config configs/train/nested.yaml --fold {0,1,2}   -> checkpoints/nested_fold<k>.ckpt
# Decision: default.yaml keeps validation: test_fold, so that it still reproduces the shipped
# checkpoints/fold<k>.ckpt and reports/eval/; this file is the protocol for new results. A shrec16
# config without data.validation gets engine (the nested protocol).
# This file holds only what differs from the defaults (mmpartial/models/train_settings.py): the nested
# protocol itself is the default there (data.validation: engine; data.nested: per_class 4, seed 2000,
# kinds [cut], partiality {n_vertices: [400, 3000], rotate: false, translate: 0.0}, in the full
# shape's frame like CUTS; mmpartial.models.datamodule.nested_validation). Every value in effect:
#   python train.py --config configs/train/nested.yaml --print-config
checkpoint:
  name: nested_fold{fold}.ckpt   # in checkpoint.export_dir (checkpoints/)
output:
  dir: runs/train-nested         # logs and full checkpoints (git-ignored)
