"""SHREC'16 cuts loader and the 3-fold protocol (real data via the shrec_root fixture)."""
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from mmpartial.data import Sample
from mmpartial.data import folds as folds_mod
from mmpartial.data.folds import fold_of, split
from mmpartial.data.shrec16 import (CLASSES, DataError, list_cuts, load_sample, load_shrec16, parse_name,
                                    read_baryc, read_file_faces)
from mmpartial.io import read_mesh

REPO = Path(__file__).resolve().parents[1]


def test_fold_rule_and_split():
    assert fold_of("cuts_dog_shape_12") == (12 - 1) % 3 == 2
    assert fold_of("cuts_cat_shape_1") == 0 and fold_of("cuts_cat_shape_3") == 2
    names = [f"cuts_{c}_shape_{i}" for c in CLASSES for i in range(1, 16)]
    for k in range(3):
        train, test = split(names, k)
        assert len(test) == 40 and len(train) == 80 and not set(train) & set(test)
        for c in CLASSES:  # stratified: 5 shapes of every class in each fold
            assert sum(n.startswith(f"cuts_{c}_") for n in test) == 5
    assert sorted(sum((split(names, k)[1] for k in range(3)), [])) == sorted(names)
    with pytest.raises(ValueError):
        split(names, 3)
    with pytest.raises(ValueError, match="not a SHREC"):
        fold_of("dog")


def test_protocol_yaml_is_a_copy_of_the_definition():
    cfg = yaml.safe_load((REPO / "configs" / "protocol.yaml").read_text())
    assert cfg == folds_mod.protocol()
    assert re.match(cfg["name_pattern"], "cuts_dog_shape_12")


def test_parse_name():
    assert parse_name("cuts_dog_shape_12") == ("dog", 12)
    with pytest.raises(ValueError):
        parse_name("cuts_dog_12")


def test_all_meshes_and_ground_truth_files_read(shrec_root):
    names = list_cuts(shrec_root)
    assert len(names) == 120
    assert {parse_name(n)[0] for n in names} == set(CLASSES)
    fulls = {c: read_file_faces(shrec_root / "null" / f"{c}.off") for c in CLASSES}
    n_meshes = len(fulls)
    for c in CLASSES:
        read_mesh(shrec_root / "null" / f"{c}.off", quiet=True)
    for name in names:
        cls, _ = parse_name(name)
        partial = read_mesh(shrec_root / "cuts" / f"{name}.off", quiet=True)
        n_meshes += 1
        for suffix in (".baryc_gt", ".baryc_gt_sym"):
            path = shrec_root / "cuts" / f"{name}{suffix}"
            raw = np.loadtxt(path)
            # independent of read_baryc: row count, 1-based index range, weights
            assert raw.shape == (partial.n_vertices, 4), path
            assert raw[:, 0].min() >= 1 and raw[:, 0].max() <= fulls[cls].shape[0], path
            np.testing.assert_allclose(raw[:, 1:].sum(axis=1), 1.0, atol=1e-4)
            gt = read_baryc(path, partial.n_vertices, fulls[cls].shape[0])
            np.testing.assert_array_equal(gt.tri, raw[:, 0].astype(int) - 1)
    assert n_meshes == 128


def test_load_sample_structure(shrec_root):
    s = load_sample(shrec_root, "cuts_dog_shape_12")
    assert isinstance(s, Sample) and s.cls == "dog" and s.fold == 2
    assert s.full.n_vertices == 10000
    assert s.gt_full.dtype == bool and s.gt_full.shape == (10000,)
    assert s.gt_partial.all() and s.gt_partial.shape == (s.partial.n_vertices,)
    assert s.corr.dtype == np.int64 and s.corr.min() >= 0 and s.corr.max() < 10000
    assert s.gt_full_sym is not None and s.gt_full_sym.shape == (10000,)
    # corr: vertex of largest barycentric weight, checked from the raw file
    raw = np.loadtxt(shrec_root / "cuts" / "cuts_dog_shape_12.baryc_gt")
    F = read_file_faces(shrec_root / "null" / "dog.off")
    expect = F[raw[:, 0].astype(int) - 1, np.argmax(raw[:, 1:], axis=1)]
    np.testing.assert_array_equal(s.corr, expect)
    # every matched full vertex lies in the region (within one ring at the boundary: corr is the
    # nearest corner of the ground-truth triangle, which can be just outside)
    assert s.gt_full[s.corr].mean() > 0.97


def test_full_shapes_shared_between_samples_of_a_class(shrec_root):
    ss = load_shrec16(shrec_root, ["cuts_wolf_shape_1", "cuts_wolf_shape_2", "cuts_cat_shape_1"])
    assert ss[0].full is ss[1].full and ss[0].full is not ss[2].full
    assert [s.fold for s in ss] == [0, 1, 0]


def test_cat_ground_truth_indexes_file_faces(shrec_root):
    # cat.off has 12 duplicated faces that validation removes; ground truth refers to file faces
    full = read_mesh(shrec_root / "null" / "cat.off", quiet=True)
    file_F = read_file_faces(shrec_root / "null" / "cat.off")
    assert file_F.shape[0] == 19940 and full.n_faces <= file_F.shape[0]
    s = load_sample(shrec_root, "cuts_cat_shape_1")
    assert s.corr.max() < full.n_vertices


def test_bad_ground_truth_files_raise(tmp_path):
    p = tmp_path / "x.baryc_gt"
    p.write_text("1 0.5 0.5 0\n2 1 0 0\n")
    gt = read_baryc(p, 2, 5)
    np.testing.assert_array_equal(gt.tri, [0, 1])
    with pytest.raises(DataError, match="2 rows, the partial shape has 3"):
        read_baryc(p, 3, 5)
    p.write_text("0 0.5 0.5 0\n2 1 0 0\n")
    with pytest.raises(DataError, match=r"row 1 has triangle 0, outside \[1, 5\] \(1-based\)"):
        read_baryc(p, 2, 5)
    p.write_text("1 0.5 0.7 0\n2 1 0 0\n")
    with pytest.raises(DataError, match="not barycentric"):
        read_baryc(p, 2, 5)
    with pytest.raises(DataError, match="no such file"):
        read_baryc(tmp_path / "missing.baryc_gt", 2, 5)
    with pytest.raises(DataError, match="cuts/ and null/"):
        list_cuts(tmp_path)


def test_ground_truth_cache_gives_the_same_samples(shrec_root, tmp_path):
    from mmpartial.cache import OperatorCache

    cache = OperatorCache(tmp_path / "cache")
    names = ["cuts_wolf_shape_4", "cuts_wolf_shape_5"]
    plain = load_shrec16(shrec_root, names)
    first = load_shrec16(shrec_root, names, cache=cache)
    again = load_shrec16(shrec_root, names, cache=cache)
    assert cache.misses == 2 and cache.hits == 2
    for a, b, c in zip(plain, first, again):
        for key in ("gt_full", "gt_full_sym", "corr", "gt_partial"):
            np.testing.assert_array_equal(getattr(a, key), getattr(c, key))
            np.testing.assert_array_equal(getattr(b, key), getattr(c, key))
        assert c.gt_full.dtype == bool and c.corr.dtype == np.int64


def test_inspect_subcommand(shrec_root, tmp_path, capsys):
    import json

    from mmpartial.cli import main

    assert main(["inspect", "--data-root", str(shrec_root.parent), "--classes", "wolf", "--no-sym",
                 "--no-png", "--no-baselines", "--out-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "wolf" in out and "region area / partial area" in out
    doc = json.loads((tmp_path / "gt_area.json").read_text())
    assert doc["summary"]["n_shapes"] == 15 and len(doc["shapes"]) == 15
    assert doc["summary"]["per_class"]["wolf"]["folds"] == {"0": ["1", "4", "7", "10", "13"],
                                                            "1": ["2", "5", "8", "11", "14"],
                                                            "2": ["3", "6", "9", "12", "15"]}
