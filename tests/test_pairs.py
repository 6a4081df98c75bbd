"""Generic pair format (shapes/*.off + maps/<partial>_<full>.map), fixture written on the fly."""
import numpy as np
import pytest

from mmpartial.data.pairs import PairFormatError, list_pairs, load_pairs, read_map, split_map_name, write_pairs
from mmpartial.data.synthetic import make_benchmark
from mmpartial.operators import lumped_mass
from mmpartial.scores import iou


@pytest.fixture(scope="module")
def bench():
    return make_benchmark(seed=0, n_classes=2, poses_per_class=1, partials_per_pose=2)


def test_round_trip(tmp_path, bench):
    write_pairs(tmp_path, bench)
    assert sorted(p.name for p in (tmp_path / "shapes").glob("*.off")) == sorted(
        [s.name + ".off" for s in bench] + ["syn_biped_full.off", "syn_quadruped_full.off"])
    pairs = list_pairs(tmp_path)
    assert pairs == sorted((s.name, s.full.name) for s in bench)
    loaded = {s.name: s for s in load_pairs(tmp_path)}
    for s in bench:
        t = loaded[s.name]
        np.testing.assert_array_equal(t.partial.V, s.partial.V)  # %.17g: lossless
        np.testing.assert_array_equal(t.partial.F, s.partial.F)
        np.testing.assert_array_equal(t.corr, s.corr)
        assert t.gt_partial.all() and t.cls == s.full.name
        # the region derived from the map agrees with the exact synthetic region
        assert iou(t.gt_full, s.gt_full, lumped_mass(s.full.V, s.full.F)) > 0.88
    a, b = [loaded[s.name] for s in bench if s.cls == "quadruped"]
    assert a.full is b.full  # one full Mesh per full shape


def test_unmatched_vertices(tmp_path, bench):
    s = bench[0]
    write_pairs(tmp_path, [s])
    path = tmp_path / "maps" / f"{s.name}_{s.full.name}.map"
    corr = np.loadtxt(path, dtype=int)
    corr[: len(corr) // 3] = -1
    np.savetxt(path, corr, fmt="%d")
    t = load_pairs(tmp_path)[0]
    assert (t.gt_partial == (corr >= 0)).all() and (t.corr[~t.gt_partial] == -1).all()
    full_region = load_pairs_region(s)
    assert t.gt_full.sum() < full_region.sum()


def load_pairs_region(s):
    from mmpartial.data.groundtruth import region_from_vertex_map
    return region_from_vertex_map(s.full, s.partial.F, s.corr)


def test_shrec_names_get_folds(tmp_path, bench):
    s = bench[0]
    from dataclasses import replace
    r = replace(s, name="cuts_dog_shape_12")
    write_pairs(tmp_path, [r], full_names=["dog"])
    t = load_pairs(tmp_path)[0]
    assert (t.name, t.cls, t.fold) == ("cuts_dog_shape_12", "dog", 2)


def test_bad_maps_and_names(tmp_path):
    p = tmp_path / "a.map"
    p.write_text("0\n1\n-1\n")
    np.testing.assert_array_equal(read_map(p, 3, 2), [0, 1, -1])
    with pytest.raises(PairFormatError, match="3 entries, the partial shape has 4"):
        read_map(p, 4, 2)
    p.write_text("0\n5\n-1\n")
    with pytest.raises(PairFormatError, match=r"line 2 = 5 is not in \[-1, 1\]"):
        read_map(p, 3, 2)
    p.write_text("0\n1.5\n-1\n")
    with pytest.raises(PairFormatError, match="integers"):
        read_map(p, 3, 2)
    assert split_map_name("cuts_dog_shape_1_dog", ["cuts_dog_shape_1", "dog"]) == ("cuts_dog_shape_1", "dog")
    with pytest.raises(PairFormatError, match="no split"):
        split_map_name("x_y", ["x"])
    with pytest.raises(PairFormatError, match="2 splits"):
        split_map_name("a_b_c", ["a", "b_c", "a_b", "c"])
    with pytest.raises(PairFormatError, match="shapes/ and maps/"):
        list_pairs(tmp_path)


def test_shrec_sample_through_pair_format(tmp_path, shrec_root):
    """A SHREC'16 cut written as a vertex map (DPFM's preprocessing) gives nearly the same region."""
    from mmpartial.data.shrec16 import load_sample

    s = load_sample(shrec_root, "cuts_horse_shape_5")
    write_pairs(tmp_path, [s])
    t = load_pairs(tmp_path)[0]
    assert t.cls == "horse" and t.fold == 1
    assert iou(t.gt_full, s.gt_full, lumped_mass(s.full.V, s.full.F)) > 0.95
