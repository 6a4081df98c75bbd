# The refinement settings of the nested protocol (issue 16), re-chosen on its validation pairs only:
# 16 engine plane cuts of the SHREC'16 null shapes (configs/train/nested.yaml, seed 2000), corrupted
# ground-truth starts, `python reports/eval/nested/choices.py run && ... summary` ->
# reports/eval/nested/choices.json. Fields not named here are RefineConfig's defaults (whose
# optimiser, working resolution and mask rule were chosen on CUTS shapes of the test folds).
optimizer: adam          # adam 0.802 > L-BFGS 0.787 (n_work 1500), 0.790 (1000), 0.782 (2500)
n_work: 1500
threshold: 0.8           # the historical grid and objective (largest worst-corruption gain)
min_component: 0.0
rings: -1
