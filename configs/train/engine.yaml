# The zero-shot recipe (issue 12): SHREC'16 CUTS + partiality-engine pairs from every TOSCA pose and
# the SHREC'16 null shapes; scale normalised before decimation; validation on engine pairs of the
# training subjects drawn with another seed (never a test shape).
#   shipped model:        python train.py --config configs/train/engine.yaml --fold all
#   leave-one-subject-out: ... --fold all --data.holdout_subjects [cat] --checkpoint.name loso_cat.ckpt
#   CUTS folds:           ... --fold K  (test = CUTS fold K; validation = engine pairs)
seed: 0
threads: 1
data:
  dataset: sources
  cache: null
  prescale: true            # unit full area before decimation (decimation is not scale-equivariant)
  n_full: 2000
  n_partial: 1000
  k: 64
  n_samples: 256
  num_workers: 0
  holdout_subjects: []      # leave-one-subject-out: every source of these subjects is left out
  sources:
    shrec16: ../shared/data/shrec16
    tosca: ../shared/data/tosca/tosca_hires_76.tar.xz
    null: ../shared/data/shrec16/null
    template_vertices: 6000
    pairs_per_subject: 32
    validation_pairs_per_subject: 4
    seed: 0
    partiality: {n_vertices: [400, 3000], noise: 0.1}
model:
  features: hks
  n_hks: 16
  hks_t_min: 0.001
  hks_t_max: 1.0
  width: 64
  n_blocks: 4
  head_blocks: 2
  n_attention: 2
  heads: 4
  dropout: 0.0
  diffusion_t_min: 0.001
  diffusion_t_max: 0.1
  match_score: true
loss:
  bce: 1.0
  dice: 1.0
  partial_weight: 0.5
  correspondence: 1.0
  temperature: 0.07
optim:
  lr: 0.001
  weight_decay: 0.0001
  scheduler: cosine
  warmup_epochs: 1
  min_lr_ratio: 0.05
augment:
  rotation: so3
  independent: true
trainer:
  max_epochs: 8
  accelerator: cpu
  devices: 1
  strategy: auto
  deterministic: true
  check_val_every_n_epoch: 1
  log_every_n_steps: 10
  gradient_clip_val: 1.0
  num_sanity_val_steps: 0
checkpoint:
  export_dir: checkpoints
  name: engine.ckpt
output:
  dir: runs/train-engine
