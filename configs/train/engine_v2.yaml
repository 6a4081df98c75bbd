# The zero-shot recipe, second version (session 5, issue 12): configs/train/engine.yaml plus
#  * the SHREC'16 null shapes as engine sources (engine.yaml meant to have them, but its bare YAML
#    `null:` key read as no key; quoted here), so 20 % of the draws are a null shape against itself;
#  * `stretch: 0.15`: every training draw's partial source and full shape are each stretched along
#    three random axes by up to exp(+-0.15) (0.86-1.16), independently, so partial and full differ
#    in proportions as two subjects do (a scan of one person against another's template). Validation
#    draws are not stretched. 0.15 was fixed before training (not tuned).
# Shipped only if it beats engine.ckpt on training-side validation (reports/generalisation/validate.py).
#   python train.py --config configs/train/engine_v2.yaml --fold all
data:
  dataset: sources
  prescale: true
  sources:
    shrec16: ../shared/data/shrec16
    tosca: ../shared/data/tosca/tosca_hires_76.tar.xz
    "null": ../shared/data/shrec16/null
    pairs_per_subject: 48
    validation_pairs_per_subject: 4
    partiality: {n_vertices: [400, 3000], noise: 0.1}
    stretch: 0.15
optim:
  warmup_epochs: 1
trainer:
  max_epochs: 12
  check_val_every_n_epoch: 1
checkpoint:
  name: engine_v2.ckpt
  export_dir: runs/engine_v2
output:
  dir: runs/train-engine_v2
