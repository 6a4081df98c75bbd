# Zero-shot evaluation on the generic pair format (shapes/*.off + maps/<partial>_<full>.map).
# python eval.py --config configs/eval/pairs.yaml --root PATH/TO/PAIRS --init onnx
dataset: pairs
root: null                       # the folder holding shapes/ and maps/
fold: all                        # pair data have no folds
init: learned
refine: dual
checkpoint: checkpoints/all.ckpt # model trained on all 120 CUTS shapes
onnx: checkpoints/all.onnx
out: runs/eval/{name}/{init}-{refine}{dec}
