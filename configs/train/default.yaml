# Default training config (issue 5): fits one SHREC'16 fold on a 2-core CPU.
# python train.py --config configs/train/default.yaml --fold {0,1,2}
# Historical protocol: the checkpoint is chosen by val_iou on the TEST fold (data.validation: test_fold),
# kept so that this file reproduces the shipped checkpoints/fold<k>.ckpt and reports/eval/. New results use
# configs/train/nested.yaml (validation on engine cuts of the null shapes, issue 16; docs/protocol.md).
seed: 0
threads: 1                 # torch intra-op threads (the CPU is shared); null = torch default
data:
  dataset: shrec16
  root: ../shared/data/shrec16   # relative to the repository root
  cache: null              # OperatorCache folder; null = $MMPARTIAL_CACHE or ~/.cache/mmpartial
  n_full: 2000             # working resolution of the full shape (decimated)
  n_partial: 1000          # working resolution of the partial shape (decimated when larger)
  k: 64                    # eigenbasis size
  n_samples: 256           # farthest-point samples per shape for cross-attention
  num_workers: 0
  classes: null           # optional subset of SHREC classes (null = all 8)
  validation: test_fold    # test_fold (historical, optimistic) | engine (nested; see configs/train/nested.yaml)
model:
  features: hks            # hks | xyz | hks+xyz
  n_hks: 16
  hks_t_min: 0.001         # HKS times, in units of the full shape's area (normalised to 1)
  hks_t_max: 1.0
  width: 64
  n_blocks: 4
  head_blocks: 2
  n_attention: 2
  heads: 4
  dropout: 0.0
  diffusion_t_min: 0.001   # initial learned diffusion times, log-spaced over channels
  diffusion_t_max: 0.1
  match_score: true        # add best cross-attention logit per head as a feature
loss:
  bce: 1.0                 # class-balanced, area-weighted BCE
  dice: 1.0                # soft area-weighted Dice
  partial_weight: 0.5      # weight of the partial shape's mask loss
  correspondence: 1.0      # InfoNCE on extractor features with the ground-truth map (0 = off)
  temperature: 0.07
optim:
  lr: 0.001
  weight_decay: 0.0001
  scheduler: cosine        # cosine | none (per epoch)
  warmup_epochs: 2
  min_lr_ratio: 0.05
augment:
  rotation: so3            # so3 | z | none (only acts on xyz features)
  independent: true        # rotate partial and full independently
trainer:
  max_epochs: 18
  accelerator: cpu
  devices: 1
  strategy: auto
  deterministic: true
  check_val_every_n_epoch: 2
  log_every_n_steps: 10
  gradient_clip_val: 1.0
  num_sanity_val_steps: 0
checkpoint:
  export_dir: checkpoints  # best checkpoint per fold (weights only) -> checkpoints/fold<k>.ckpt
output:
  dir: runs/train          # logs and full checkpoints (git-ignored)
