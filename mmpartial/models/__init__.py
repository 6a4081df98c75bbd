"""The learned initialisation: DiffusionNet + DPFM-style overlap network (see docs/learning.md).

``OverlapNet`` (:mod:`.overlap`) is the plain-tensor torch module; ``OverlapModule``
(:mod:`.lightning`) trains it; ``PairDataset`` (:mod:`.dataset`) prepares pairs with cached operators.
"""
