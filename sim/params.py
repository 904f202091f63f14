"""Validated parameter dataclasses: every field has a unit, a range and a default.

A parameter group is a frozen dataclass whose fields are declared with
:func:`param`.  :func:`build` turns a plain dict (from TOML) into that
dataclass, checking every key, type and range and naming the offending key in
a :class:`ParamError` when something is wrong.  Nested groups are fields whose
type is another parameter dataclass.
"""
from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import MISSING, dataclass, field, fields, is_dataclass
from typing import Any


class ParamError(ValueError):
    """A parameter file or override is invalid; the message says how to fix it."""


def param(default: Any, *, unit: str, doc: str, lo: float | None = None, hi: float | None = None,
          choices: tuple | None = None) -> Any:
    """Declare a parameter field with its unit, allowed range or choices, and default."""
    meta = {"unit": unit, "doc": doc, "lo": lo, "hi": hi, "choices": choices}
    if isinstance(default, (list, tuple)):
        value = tuple(default)
        return field(default_factory=lambda: value, metadata=meta)
    return field(default=default, metadata=meta)


def group(cls: type) -> Any:
    """Declare a nested parameter group with all its defaults."""
    return field(default_factory=cls, metadata={"unit": "", "doc": cls.__doc__ or "", "lo": None, "hi": None,
                                                "choices": None})


def display_key(key: str) -> str:
    """A key as it appears in a message: as it is, or quoted when it is empty or has unprintable characters
    (a message stays one line)."""
    return key if key and key.isprintable() else repr(key)


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is tuple:
        (inner, *_rest) = typing.get_args(tp)
        return f"list of {_type_name(inner)}"
    return getattr(tp, "__name__", str(tp))


def _coerce(value: Any, tp: Any, key: str, meta: dict) -> Any:
    origin = typing.get_origin(tp)
    if origin is tuple:
        inner = typing.get_args(tp)[0]
        if not isinstance(value, (list, tuple)):
            raise ParamError(f"{key}: expected a list of {_type_name(inner)}, found {value!r}")
        return tuple(_coerce(v, inner, f"{key}[{i}]", meta) for i, v in enumerate(value))
    if tp is bool:
        if not isinstance(value, bool):
            raise ParamError(f"{key}: expected true or false, found {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParamError(f"{key}: expected an integer, found {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParamError(f"{key}: expected a number ({meta['unit'] or 'no unit'}), found {value!r}")
        try:
            value = float(value)
        except OverflowError:  # an integer beyond the float range (TOML integers have no size limit here)
            raise ParamError(f"{key}: expected a finite number, found an integer of {len(str(abs(value)))} digits, "
                             f"too large for a float") from None
        if not math.isfinite(value):
            raise ParamError(f"{key}: expected a finite number, found {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ParamError(f"{key}: expected a string, found {value!r}")
        return value
    raise TypeError(f"unsupported parameter type {tp!r} for {key}")


def _check_range(value: Any, key: str, meta: dict) -> None:
    items = value if isinstance(value, tuple) else (value,)
    for item in items:
        if meta["choices"] is not None and item not in meta["choices"]:
            allowed = ", ".join(repr(c) for c in meta["choices"])
            raise ParamError(f"{key}: {item!r} is not allowed; choose one of {allowed}")
        lo, hi = meta["lo"], meta["hi"]
        if isinstance(item, (int, float)) and not isinstance(item, bool):
            if (lo is not None and item < lo) or (hi is not None and item > hi):
                raise ParamError(f"{key}: {item!r} is out of range; allowed {lo} to {hi} {meta['unit']}".rstrip())


def build(cls: type, data: dict, *, prefix: str = "") -> Any:
    """Build the parameter dataclass ``cls`` from ``data``, validating every key."""
    if not isinstance(data, dict):
        raise ParamError(f"{prefix.rstrip('.') or 'scenario'}: expected a table, found {data!r}")
    hints = typing.get_type_hints(cls)
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        key = display_key(prefix + unknown[0])
        allowed = ", ".join(sorted(known))
        raise ParamError(f"{key}: unknown key; allowed keys here are {allowed}")
    kwargs = {}
    for name, f in known.items():
        key = prefix + name
        tp = hints[name]
        if name not in data:
            continue
        value = data[name]
        if is_dataclass(tp):
            kwargs[name] = build(tp, value, prefix=key + ".")
            continue
        value = _coerce(value, tp, key, f.metadata)
        _check_range(value, key, f.metadata)
        kwargs[name] = value
    obj = cls(**kwargs)
    check = getattr(obj, "validate", None)
    if check is not None:
        check()
    return obj


def check_defaults(cls: type, *, prefix: str = "") -> None:
    """Raise if a default of ``cls`` (or of a nested group) violates its own range."""
    obj = cls()
    for f in fields(cls):
        value = getattr(obj, f.name)
        if is_dataclass(value):
            check_defaults(type(value), prefix=prefix + f.name + ".")
        else:
            _check_range(value, prefix + f.name, f.metadata)


def to_dict(obj: Any) -> dict:
    """The fully resolved parameters as plain TOML/JSON-compatible data."""
    out = {}
    for f in fields(obj):
        value = getattr(obj, f.name)
        if is_dataclass(value):
            out[f.name] = to_dict(value)
        elif isinstance(value, tuple):
            out[f.name] = list(value)
        else:
            out[f.name] = value
    return out


def describe(cls: type, *, prefix: str = "") -> list[tuple[str, str, str, str, str]]:
    """(key, type, unit, allowed, default, doc) rows documenting every parameter."""
    rows = []
    hints = typing.get_type_hints(cls)
    obj = cls()
    for f in fields(cls):
        key = prefix + f.name
        tp = hints[f.name]
        if is_dataclass(tp):
            rows.extend(describe(tp, prefix=key + "."))
            continue
        meta = f.metadata
        if meta["choices"] is not None:
            allowed = " | ".join(str(c) for c in meta["choices"])
        elif meta["lo"] is not None or meta["hi"] is not None:
            allowed = f"{meta['lo']} .. {meta['hi']}"
        else:
            allowed = "any"
        rows.append((key, _type_name(tp), meta["unit"], allowed, repr(getattr(obj, f.name)), meta["doc"]))
    return rows


def replace_path(obj: Any, path: list[str], value: Any) -> Any:
    """A copy of ``obj`` with the nested field at ``path`` replaced (no validation)."""
    head, *rest = path
    if not rest:
        return dataclasses.replace(obj, **{head: value})
    return dataclasses.replace(obj, **{head: replace_path(getattr(obj, head), rest, value)})


__all__ = ["ParamError", "display_key", "param", "group", "build", "check_defaults", "to_dict", "describe", "replace_path",
           "dataclass", "MISSING"]
