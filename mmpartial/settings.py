"""One configuration mechanism: typed (nested) dataclasses, loaded from an optional YAML file and
dotted overrides.

    cfg = load(RefineConfig, "my.yaml", ["--max_iter", "30", "n_work=null"])

* Defaults live only in the dataclasses; a YAML file (optional) and then the overrides change them.
* Overrides are ``--a.b value``, ``--a.b=value`` or ``a.b=value`` strings (values parsed as YAML:
  ``null``, ``3``, ``[0.6, 1.2]``), or a mapping ``{"a.b": value}`` of values already parsed.
* A field whose type is a dataclass is a section, built recursively (``--refine_settings.k 8``); a
  ``dict`` field takes any keys (``--synthetic.seed 3``); an unknown key is refused with an error
  naming the file or flag and listing the known keys.
* Validation is each dataclass's own ``__post_init__``; its errors are re-raised as
  :class:`SettingsError` (or the ``error`` class given) prefixed with the section.
"""
from __future__ import annotations

import copy
import dataclasses
import typing
from collections.abc import Mapping
from pathlib import Path

import yaml


class SettingsError(ValueError):
    """An unknown key, a malformed flag, or a value a settings dataclass refuses."""


def parse_overrides(args, error=SettingsError, what="settings look like --key value or key=value", bare=True):
    """``["--a.b", "v", "--c=v", "d=v"]`` -> ``[("a.b", v), ("c", v), ("d", v)]``, values parsed as YAML.

    ``bare``: accept ``d=v`` without the dashes (the ``--set KEY=VALUE`` items). Raises ``error`` (an
    exception class) naming the offending argument.
    """
    args = list(args)
    pairs, i = [], 0
    while i < len(args):
        a = args[i]
        if a.startswith("--") and "=" not in a:
            if i + 1 >= len(args):
                raise error(f"setting {a} has no value")
            key, val = a[2:], args[i + 1]
            i += 2
        elif "=" in a and (bare or a.startswith("--")):
            key, val = (a[2:] if a.startswith("--") else a).split("=", 1)
            i += 1
        else:
            raise error(f"unexpected argument {a!r} ({what})")
        key = key.strip()
        if not key:
            raise error(f"{a!r}: no setting name")
        pairs.append((key, yaml.safe_load(val)))
    return pairs


def _fields(cls) -> dict:
    """{name: (field, type)} of a dataclass, the types resolved (``from __future__`` annotations)."""
    try:
        hints = typing.get_type_hints(cls)
    except (NameError, TypeError):
        hints = {}
    return {f.name: (f, hints.get(f.name, f.type)) for f in dataclasses.fields(cls)}


def _section(tp):
    """The dataclass type of a section field, else None."""
    return tp if isinstance(tp, type) and dataclasses.is_dataclass(tp) else None


def _is_dict(field, tp) -> bool:
    origin = typing.get_origin(tp) or tp
    return origin is dict or (field.default_factory is dict)


def _default(field):
    if field.default is not dataclasses.MISSING:
        return copy.deepcopy(field.default)
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return None


def _unknown(cls, key: str, where: str, prefix: str, error):
    known = ", ".join(sorted(_fields(cls)))
    return error(f"{where}: unknown setting {prefix + key!r}; known{' in ' + prefix[:-1] if prefix else ''}: {known}")


def _merge(cls, data: dict, raw, where: str, prefix: str, error) -> None:
    """Merge the mapping ``raw`` (a YAML file's, or one section's) into ``data``, checking its keys."""
    if not isinstance(raw, Mapping):
        raise error(f"{where}: {prefix[:-1] or 'the settings'} must be a mapping of settings, got {raw!r}")
    fields = _fields(cls)
    for key, val in raw.items():
        if key is None:
            raise error(f"{where}: a key {prefix}null is YAML's null, not a name: quote it (\"null\": ...)")
        key = str(key).replace("-", "_")
        if key not in fields:
            raise _unknown(cls, key, where, prefix, error)
        field, tp = fields[key]
        sub = _section(tp)
        if sub is not None:
            _merge(sub, data.setdefault(key, {}), val, where, f"{prefix}{key}.", error)
        elif isinstance(val, Mapping) and _is_dict(field, tp):
            base = data.get(key)
            data[key] = {**(base if isinstance(base, dict) else _default(field) or {}), **val}
        else:
            data[key] = val


def _set(cls, data: dict, parts: list, value, where: str, prefix: str, error) -> None:
    """Set the dotted ``parts`` (already split) to ``value`` in ``data``."""
    fields = _fields(cls)
    key = parts[0].replace("-", "_")
    if key not in fields:
        raise _unknown(cls, key, where, prefix, error)
    field, tp = fields[key]
    sub = _section(tp)
    if len(parts) == 1:
        _merge(cls, data, {key: value}, where, prefix, error)
    elif sub is not None:
        _set(sub, data.setdefault(key, {}), parts[1:], value, where, f"{prefix}{key}.", error)
    elif _is_dict(field, tp):
        node = data.get(key)
        node = data[key] = dict(node) if isinstance(node, dict) else (_default(field) or {})
        for p in parts[1:-1]:
            nxt = node.get(p)
            node = node.setdefault(p, {}) if nxt is None else nxt
            if not isinstance(node, dict):
                raise error(f"{where}: {p!r} is not a section")
        node[parts[-1]] = value
    else:
        raise error(f"{where}: {prefix + key!r} is a value, not a section")


def _section_base(field, sub):
    """A section field's own default when it differs from its class's defaults (e.g. a
    ``default_factory`` giving ``Partiality(rotate=False)``), so that settings given for a part of the
    section change that default rather than the class's; else None."""
    base = _default(field)
    if not isinstance(base, sub):
        return None
    try:
        return None if base == sub() else base
    except (TypeError, ValueError):
        return base


def _build(cls, data: dict, prefix: str, error, base=None):
    fields = _fields(cls)
    kwargs = {}
    for key, val in data.items():
        field, tp = fields[key]
        sub = _section(tp)
        kwargs[key] = _build(sub, val, f"{prefix}{key}.", error, _section_base(field, sub)) if sub is not None \
            else val
    try:
        return cls(**kwargs) if base is None else dataclasses.replace(base, **kwargs)
    except error:
        raise
    except (ValueError, TypeError) as exc:
        raise error(f"{prefix[:-1] + ': ' if prefix else ''}{exc}") from exc


def gather(cls, path=None, overrides=(), error=SettingsError, first=None) -> dict:
    """The settings given for ``cls`` (first, the file, the overrides), keys checked, not yet built:
    nested dicts in the order given. :func:`load` builds them; a caller that records what was given
    (e.g. an evaluation's settings key) keeps this dict too."""
    data: dict = {}
    for key, val in (first or {}).items():
        _set(cls, data, key.split("."), val, "defaults", "", error)
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise error(f"{path}: no such config file")
        try:
            raw = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise error(f"{path}: not valid YAML ({exc})") from exc
        _merge(cls, data, raw or {}, str(path), "", error)
    if isinstance(overrides, Mapping):
        items = [(str(k), v, str(k)) for k, v in overrides.items()]
    else:
        items = [(k, v, f"--{k}") for k, v in parse_overrides(overrides, error)]
    for key, val, where in items:
        _set(cls, data, key.split("."), val, where, "", error)
    return data


def build(cls, data: dict, error=SettingsError):
    """The dataclass ``cls`` from checked settings (:func:`gather`), sections built recursively."""
    return _build(cls, copy.deepcopy(data), "", error)


def load(cls, path=None, overrides=(), error=SettingsError, first=None):
    """An instance of the dataclass ``cls``: its defaults, then the YAML file at ``path`` (optional),
    then ``overrides`` (flags or a ``{dotted key: value}`` mapping, see the module docstring).

    ``error``: the exception class raised (default :class:`SettingsError`); ``first``: a ``{dotted
    key: value}`` mapping applied before the file (a caller's own defaults, e.g. a name from the file's).
    """
    return build(cls, gather(cls, path, overrides, error, first), error)


def to_dict(obj) -> dict:
    """A settings dataclass as plain data (sections as dicts, tuples as lists), e.g. to write YAML/JSON."""

    def plain(v):
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        return v

    return plain(dataclasses.asdict(obj))
