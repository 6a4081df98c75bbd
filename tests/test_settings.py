"""The one settings loader: YAML then dotted overrides onto nested dataclasses, unknown keys refused."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pytest
import yaml

from mmpartial.settings import SettingsError, load, parse_overrides, to_dict

REPO = Path(__file__).resolve().parents[1]


@dataclass
class Inner:
    k: int = 3
    widths: tuple = (1.0, 2.0)
    band: float | None = None

    def __post_init__(self):
        if self.k < 1:
            raise ValueError(f"need k >= 1, got {self.k}")
        self.widths = tuple(self.widths)


@dataclass
class Outer:
    name: str = "x"
    inner: Inner = field(default_factory=Inner)
    extra: dict = field(default_factory=dict)


def test_defaults_yaml_then_overrides(tmp_path):
    assert load(Outer) == Outer()
    p = tmp_path / "s.yaml"
    p.write_text("name: y\ninner: {k: 5}\nextra: {a: 1}\n")
    s = load(Outer, p, ["--inner.band", "0.5", "--extra.b.c=2", "inner.widths=[3, 4]", "--name", "z"])
    assert s == Outer(name="z", inner=Inner(k=5, widths=(3, 4), band=0.5), extra={"a": 1, "b": {"c": 2}})
    assert load(Outer, p, {"inner.k": 7, "inner.band": None}).inner == Inner(k=7)  # a mapping of parsed values
    assert load(Outer, None, ["--inner.band", "null"]).inner.band is None  # YAML null is a value
    assert to_dict(s) == {"name": "z", "inner": {"k": 5, "widths": [3, 4], "band": 0.5},
                          "extra": {"a": 1, "b": {"c": 2}}}


def test_unknown_keys_name_the_source_and_the_known_keys(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("inner: {kk: 1}\n")
    with pytest.raises(SettingsError, match=r"bad\.yaml: unknown setting 'inner\.kk'; known in inner: band, k, widths"):
        load(Outer, p)
    with pytest.raises(SettingsError, match=r"--nope: unknown setting 'nope'; known: extra, inner, name"):
        load(Outer, None, ["--nope", "1"])
    with pytest.raises(SettingsError, match=r"--name\.a: 'name' is a value, not a section"):
        load(Outer, None, ["--name.a", "1"])
    with pytest.raises(SettingsError, match="must be a mapping"):
        load(Outer, None, ["--inner", "3"])
    with pytest.raises(SettingsError, match="no such config file"):
        load(Outer, tmp_path / "absent.yaml")


def test_validation_is_the_dataclass_own_and_errors_keep_their_class():
    with pytest.raises(SettingsError, match=r"^inner: need k >= 1, got 0"):
        load(Outer, None, ["inner.k=0"])

    class MyError(ValueError):
        pass

    with pytest.raises(MyError, match="unknown setting"):
        load(Outer, None, ["--zz", "1"], error=MyError)


def test_flag_syntax():
    assert parse_overrides(["--a.b", "1", "--c=x y", "d=[1, 2]"]) == [("a.b", 1), ("c", "x y"), ("d", [1, 2])]
    with pytest.raises(SettingsError, match="has no value"):
        parse_overrides(["--a"])
    with pytest.raises(SettingsError, match="unexpected argument"):
        parse_overrides(["a"])
    with pytest.raises(KeyError, match="unexpected argument"):  # train.py's flags: no bare key=value
        parse_overrides(["a=1"], KeyError, bare=False)


def test_refine_defaults_live_in_the_dataclass():
    """configs/refine/default.yaml is a reference copy for users: every field, the dataclass's values."""
    from mmpartial.align import RefineConfig

    ref = REPO / "configs/refine/default.yaml"
    assert set(yaml.safe_load(ref.read_text())) == set(to_dict(RefineConfig()))
    assert load(RefineConfig, ref) == RefineConfig()


def test_evaluation_settings_keep_their_key_and_settings_json(tmp_path):
    """The typed evaluation settings hash to the keys of the dict settings before them (resume)."""
    from mmpartial.evaluation import EvalError, EvalSettings, load_settings, settings_dict, settings_key

    cfg = load_settings(REPO / "configs/eval/default.yaml")
    assert settings_key(cfg) == settings_key(load_settings()) == settings_key(EvalSettings()) == "489b494d8787b4f7"
    assert settings_dict(cfg) == settings_dict(EvalSettings())  # configs/eval/default.yaml: the defaults
    syn = load_settings(REPO / "configs/eval/synthetic.yaml")
    assert settings_key(syn) == "e8ffb6de44fe733f" and syn.name == "synthetic"
    # the overrides as given (in their order), as settings.json always held them
    assert list(settings_dict(syn)["refine_settings"]) == ["n_work", "k", "max_iter", "max_seconds"]
    assert syn.refine_settings.k == 10 and syn.refine_settings.n_work == 500
    zoom = load_settings(None, ["--refine", "zoomout", "--zoomout.k_full", "16"])
    assert settings_key(zoom) == "c80cfb4fe4aa5992" and settings_dict(zoom)["zoomout"] == {"k_full": 16}
    gt = load_settings(REPO / "configs/eval/synthetic.yaml", ["--init", "gt-corrupt", "--gt_corrupt.kind", "blob",
                                                              "--refine_settings.max_iter", "7"])
    assert settings_key(gt) == "f7def40728aea3f2"
    assert settings_key(load_settings(None, ["--mask_rule", "expected_iou"])) == "58c3c57da59d6960"
    off = load_settings(None, ["--refine", "off", "--fold", "1", "--shard", "0/2", "--jobs", "2"])
    assert (off.fold, off.shard, off.jobs, settings_key(off)) == (1, (0, 2), 2, "a6f573b88a9fe35b")
    with pytest.raises(EvalError, match=r"--refine_settings\.max_iterr: unknown setting 'refine_settings\.max_iterr'"):
        load_settings(None, ["--refine_settings.max_iterr", "3"])
    with pytest.raises(EvalError, match="gt_corrupt.kind must be"):
        load_settings(None, ["--gt_corrupt.kind", "smear"])
    with pytest.raises(EvalError, match="refine_settings: mode must be"):
        load_settings(None, ["--refine_settings.mode", "xyz"])


def test_view_fields_added_later_keep_earlier_keys():
    """A view setting added later, at the value that acts as before it, leaves the settings key as it
    was: session 12's CUTS key with ``rigid_score_densified`` equal to ``rigid_score``; the new default
    (a threshold of its own) is a new key."""
    from mmpartial.evaluation import load_settings, settings_key, view_key
    from mmpartial.views import ViewConfig

    base = ["--fold", "all", "--init", "learned", "--refine", "zoomout", "--mask_rule", "expected_iou", "--union",
            "true", "--views", "gated", "--checkpoint", "checkpoints/nested_fold{fold}.ckpt"]

    def key(view):
        return settings_key(load_settings(REPO / "configs/eval/default.yaml", base + ["--view", view]))

    # session 19's loose-view choice acts as before at "fit" and session 20's rigid image by agreement at
    # None; their defaults ("features", 0.488) are new keys
    s12 = "{rigid_score_densified: 0.0665, loose_choice: fit, rigid_agreement: null}"
    assert key(s12) == "205897d6792fd786"   # runs/eval/nested-gated/default-s12
    assert key("{rigid_score_densified: 0.0665, rigid_agreement: null}") != "205897d6792fd786"
    assert key("{}") != "205897d6792fd786"
    assert key("{}") != key("{rigid_agreement: null}")
    assert "rigid_agreement" not in view_key(ViewConfig(rigid_agreement=None))
    assert "rigid_agreement" not in view_key(ViewConfig(), features=False)
    assert view_key(ViewConfig())["rigid_agreement"] == 0.488
    assert "loose_choice" not in view_key(ViewConfig(loose_choice="fit"))
    assert "loose_choice" not in view_key(ViewConfig(), features=False)
    assert view_key(ViewConfig())["loose_choice"] == "features"
    assert "rigid_score_densified" not in view_key(ViewConfig(min_full_vertices=0))
    assert "articulated_rigid_score" not in view_key(ViewConfig())
    assert view_key(ViewConfig(articulated_score=0.1, articulated_rigid_score=0.1))["articulated_rigid_score"] == 0.1


@dataclass
class WithOwnDefault:
    inner: Inner = field(default_factory=lambda: Inner(k=9, band=0.25))
    plain: Inner = field(default_factory=Inner)


def test_a_section_given_in_part_keeps_its_field_default(tmp_path):
    """A section whose field default differs from its class's (``default_factory=lambda: Inner(k=9)``):
    the keys given change that default, the others keep it; a bare YAML ``null:`` key is named."""
    s = load(WithOwnDefault, None, ["--inner.band", "0.5", "--plain.k", "4"])
    assert s.inner == Inner(k=9, band=0.5) and s.plain == Inner(k=4)
    assert load(WithOwnDefault).inner == Inner(k=9, band=0.25)
    with pytest.raises(SettingsError, match=r"^inner: need k >= 1"):  # validation still runs
        load(WithOwnDefault, None, ["--inner.k", "0"])
    p = tmp_path / "n.yaml"
    p.write_text("inner: {null: 3}\n")
    with pytest.raises(SettingsError, match=r"n\.yaml: a key inner\.null is YAML's null"):
        load(WithOwnDefault, p)


def test_search_settings_enter_the_key_only_for_a_multistart_that_is_not_the_papers():
    """Records of the paper's multi-start (made before ``search`` existed) keep their keys; a proposal
    search gets keys of its own; a network-initialised refinement ignores the search settings."""
    from mmpartial.evaluation import load_settings, settings_key

    def key(*flags):
        return settings_key(load_settings(REPO / "configs/eval/default.yaml", list(flags)))

    balls = key("--init", "multistart", "--refine_settings.search", "balls")
    assert balls == key("--init", "multistart", "--refine_settings.search", "balls",
                        "--refine_settings.proposal_refined", "3")
    assert key("--init", "multistart") != balls
    assert key("--init", "multistart") != key("--init", "multistart", "--refine_settings.proposal_refined", "3")
    assert key("--refine_settings.search", "balls") == key() == key("--refine_settings.proposal_balls", "7")


def test_second_opinion_is_an_evaluation_setting_with_its_own_key():
    """Off by default (the historical records keep their keys); proposals gets its own key."""
    from mmpartial.evaluation import EvalError, load_settings, pipeline_config, settings_key

    base, so = load_settings(None, []), load_settings(None, ["--second_opinion", "proposals"])
    assert base.second_opinion == "off" and pipeline_config(base).second_opinion == "off"
    assert pipeline_config(so).second_opinion == "proposals" and settings_key(so) != settings_key(base)
    with pytest.raises(EvalError, match="second_opinion"):
        load_settings(None, ["--second_opinion", "always"])
