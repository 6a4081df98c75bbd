# SHREC'16 CUTS 3-fold protocol (read by mmpartial/data/folds.py; defined only here).
# cuts_<class>_shape_<i> is in fold (i - offset) mod n_folds: stratified by class (5 shapes of each
# class per fold) and deterministic. Train on the other folds, test on one, for each fold.
dataset: shrec16_cuts
n_folds: 3
offset: 1
name_pattern: "^cuts_(?P<cls>[a-z]+)_shape_(?P<i>\\d+)$"
# decimated variants for the robustness study (fractions of each shape's vertex count)
decimation_fractions: [0.5, 0.25, 0.1]
