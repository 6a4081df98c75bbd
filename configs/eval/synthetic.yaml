# Tiny synthetic benchmark (seconds): smoke tests and CI. Needs a model (see docs/end_to_end.md) for
# init learned / onnx; gt-corrupt, none and multistart need none.
dataset: synthetic
synthetic: {seed: 0, n_classes: 2, poses_per_class: 1, partials_per_pose: 3, n_vertices: 800}
fold: all
init: gt-corrupt
refine: dual
checkpoint: checkpoints/fold{fold}.ckpt
onnx: checkpoints/fold{fold}.onnx
refine_settings: {n_work: 500, k: 10, max_iter: 15, max_seconds: 20}
baselines: {n_draws: 3, seed: 0}
cache: none
out: runs/eval/{name}/{init}-{refine}{dec}
