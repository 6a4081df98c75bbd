# Default training config (issue 5): fits one SHREC'16 fold on a 2-core CPU.
# python train.py --config configs/train/default.yaml --fold {0,1,2}
# This file holds only what differs from the defaults, which live in one place, the dataclasses of
# mmpartial/models/train_settings.py (data: SHREC'16 at 2000/1000 vertices, k 64, 256 samples; the HKS
# DiffusionNet + cross-attention model; BCE + Dice + InfoNCE; AdamW 1e-3 cosine; 18 epochs on the CPU).
# Every value in effect: python train.py --config configs/train/default.yaml --print-config
# Historical protocol: the checkpoint is chosen by val_iou on the TEST fold (data.validation: test_fold),
# kept so that this file reproduces the shipped checkpoints/fold<k>.ckpt and reports/eval/. New results use
# configs/train/nested.yaml (validation on engine cuts of the null shapes, issue 16; docs/protocol.md).
data:
  validation: test_fold    # test_fold (historical, optimistic) | engine (nested, the default)
