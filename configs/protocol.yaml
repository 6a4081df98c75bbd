# SHREC'16 CUTS 3-fold protocol: a copy of mmpartial.data.folds.Protocol for readers (the package does not
# read this file; tests/test_data_shrec16.py keeps it equal).
# cuts_<class>_shape_<i> is in fold (i - offset) mod n_folds: stratified by class (5 shapes of each
# class per fold) and deterministic. Train on the other folds, test on one, for each fold.
dataset: shrec16_cuts
n_folds: 3
offset: 1
name_pattern: "^cuts_(?P<cls>[a-z]+)_shape_(?P<i>\\d+)$"
# decimated variants for the robustness study (fractions of each shape's vertex count)
decimation_fractions: [0.5, 0.25, 0.1]
