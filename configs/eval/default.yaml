# SHREC'16 CUTS fold evaluation (issue 8). Every key can be overridden: --key value / --section.key value.
# The values here are mmpartial.evaluation.EvalSettings' defaults (tests/test_settings.py checks it).
# python eval.py --config configs/eval/default.yaml --fold all --init learned --refine dual
dataset: shrec16                 # shrec16 | pairs | synthetic
root: ../shared/data/shrec16     # relative to the repository root
decimate: null                   # vertex fraction for the density study (0.5, 0.25, 0.1)
classes: null                    # subset of classes (null: all)
names: null                      # subset of shape names (null: all)
limit_per_class: null            # at most this many shapes per class and fold (null: all)
fold: all                        # 0 | 1 | 2 | all (each fold with its own model)
init: learned                    # learned | onnx | multistart | gt-corrupt | none
refine: dual                     # dual | lbo | si | zoomout (network features + ZoomOut, init learned) | off
checkpoint: checkpoints/fold{fold}.ckpt
onnx: checkpoints/fold{fold}.onnx
threshold: 0.5                   # network probability threshold
normalize: area                  # area: both shapes scaled by 1/sqrt(area(full)); none: file units
gt_corrupt: {kind: dilate, rings: 3, fraction: 0.2, seed: 0}   # for init gt-corrupt (dilate | erode | blob)
refine_config: null              # YAML file of RefineConfig fields under refine_settings (null: none)
refine_settings: {}              # RefineConfig overrides, e.g. {max_iter: 100}
zoomout: {}                      # refine zoomout: mmpartial.fmaps.ZoomOutConfig overrides, e.g. {k_full: 16, k_full_max: 64}
baselines: {n_draws: 10, seed: 0}   # all-ones and random-region baselines (n_draws 0: off)
cache: null                      # OperatorCache folder (null: $MMPARTIAL_CACHE or ~/.cache/mmpartial; none: off)
threads: 1                       # torch / onnxruntime threads per process
jobs: 1                          # processes over shapes (joblib)
shard: null                      # i/n
progress: true
out: runs/eval/{name}/{init}-{refine}{dec}
