"""The scenario loader fuzzed: whatever the file or the --set strings, a valid Scenario or a ParamError.

Documents are written as TOML text and loaded through ``load_scenario`` exactly as the CLI
does: random tables at random depths with random keys (unicode included), random value types
(NaN, inf, integers beyond 64 bits, huge floats, strings, lists, nested tables), the real key
tree with its values replaced at random, ``base`` pointing at missing, non-string or looping
files, raw non-TOML text, and random ``--set KEY=VALUE`` strings.  Nothing is run: loading
only, so each example takes microseconds.
"""
from __future__ import annotations

import copy
import math
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sim.params import ParamError
from sim.scenario import Scenario, load_scenario, scenario_dict

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                         HealthCheck.too_slow])
KEY_TREE = scenario_dict(Scenario())


# --- a small TOML writer (the loader only reads; tomllib has no writer) ------------------------------
def _escaped(s: str) -> str:
    return '"' + "".join(c if c.isprintable() and c not in '"\\' else f"\\u{ord(c):04x}" if ord(c) < 0x10000
                         else f"\\U{ord(c):08x}" for c in s) + '"'


def _toml_key(k: str) -> str:
    return k if k and all(c.isascii() and (c.isalnum() or c in "-_") for c in k) else _escaped(k)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return _escaped(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"


def to_toml(doc: dict) -> str:
    """Every top-level key as ``k = v``; tables as inline tables (any depth)."""
    return "".join(f"{_toml_key(k)} = {_toml_value(v)}\n" for k, v in doc.items())


# --- strategies -------------------------------------------------------------------------------------
keys = st.one_of(st.sampled_from(sorted(KEY_TREE)), st.text(min_size=1, max_size=12),
                 st.sampled_from(["base", "seed", "faults", "wind", "speed_mps", "", "ü", "名前", "a.b"]))
scalars = st.one_of(
    st.booleans(),
    st.integers(),
    st.integers(min_value=-(2 ** 80), max_value=2 ** 80),
    st.integers(min_value=10 ** 300, max_value=10 ** 400),
    st.sampled_from([2 ** 63, 2 ** 64, -(2 ** 63) - 1, 10 ** 309, -(10 ** 400)]),   # beyond int64 and float
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e308, -1e308, 5e-324, float("nan"), float("inf"), -float("inf")]),
    st.text(max_size=20),
    st.sampled_from(["vision", "truth", "none", "moderate", "x", "red_car", "../nominal.toml"]),
)
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(keys, inner, max_size=4)), max_leaves=12)
documents = st.dictionaries(keys, values, max_size=6)


@st.composite
def mutated_real_scenarios(draw):
    """The real key tree (every group and key), a few leaves replaced by random values."""
    def leaves(d, path=()):
        for k, v in d.items():
            if isinstance(v, dict):
                yield from leaves(v, path + (k,))
            else:
                yield path + (k,)

    doc = copy.deepcopy(KEY_TREE)
    all_leaves = list(leaves(doc))
    for path in draw(st.lists(st.sampled_from(all_leaves), min_size=1, max_size=4)):
        node = doc
        for p in path[:-1]:
            node = node[p]
        node[path[-1]] = draw(values)
    return doc


def _check(load):
    """The property: a valid Scenario, or a ParamError with a one-line message; nothing else."""
    try:
        sc = load()
    except ParamError as exc:
        msg = str(exc)
        assert msg and "\n" not in msg, repr(msg)
        return None
    assert isinstance(sc, Scenario)
    return sc


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


@SETTINGS
@given(doc=documents)
def test_random_documents_give_a_scenario_or_a_param_error(tmp_path, doc):
    path = _write(tmp_path, "s.toml", to_toml(doc))
    _check(lambda: load_scenario(path))


@SETTINGS
@given(doc=mutated_real_scenarios())
def test_real_keys_with_random_values_give_a_scenario_or_a_param_error(tmp_path, doc):
    path = _write(tmp_path, "s.toml", to_toml(doc))
    sc = _check(lambda: load_scenario(path))
    if sc is not None:
        assert scenario_dict(sc)["seed"] == sc.seed


@SETTINGS
@given(text=st.text(max_size=200))
def test_any_text_gives_a_scenario_or_a_param_error(tmp_path, text):
    path = _write(tmp_path, "s.toml", text)
    _check(lambda: load_scenario(path))


@SETTINGS
@given(data=st.binary(max_size=64))
def test_any_bytes_give_a_scenario_or_a_param_error(tmp_path, data):
    path = tmp_path / "s.toml"
    path.write_bytes(data)
    _check(lambda: load_scenario(path))


@SETTINGS
@given(base=st.one_of(st.text(max_size=300), values,
                      st.sampled_from(["x" * 300, "/", ".", "..", "/proc/self/status", "/dev/null", "s.toml",
                                       "child.toml", "../" * 40 + "etc/passwd", "\x00", "nominal.toml"])),
       body=documents)
def test_base_pointing_anywhere_gives_a_scenario_or_a_param_error(tmp_path, base, body):
    body = {k: v for k, v in body.items() if k != "base"}
    path = _write(tmp_path, "child.toml", to_toml({"base": base, **body}))
    _check(lambda: load_scenario(path))


def test_base_loops_and_missing_bases_are_param_errors(tmp_path):
    a = _write(tmp_path, "a.toml", 'base = "b.toml"\n')
    _write(tmp_path, "b.toml", 'base = "a.toml"\n')
    for path, match in ((a, "form a loop"), (_write(tmp_path, "c.toml", 'base = "missing.toml"\n'), "not found")):
        try:
            load_scenario(path)
        except ParamError as exc:
            assert match in str(exc)
        else:
            raise AssertionError(f"{path} loaded")


set_keys = st.one_of(st.text(max_size=30),
                     st.builds(lambda g, k: f"{g}.{k}", st.sampled_from(sorted(KEY_TREE)), st.text(max_size=15)),
                     st.sampled_from(["wind.speed_mps", "faults.objects", "seed", "sensors.gps.denied", "a..b",
                                      "initial", "faults.missing_markers", "camera.width"]))
set_values = st.one_of(st.text(max_size=40), values.map(_toml_value))


@SETTINGS
@given(sets=st.lists(st.one_of(st.text(max_size=40), st.builds(lambda k, v: f"{k}={v}", set_keys, set_values)),
                     max_size=4),
       seed=st.one_of(st.none(), st.integers(min_value=-(2 ** 70), max_value=2 ** 70)))
def test_random_set_overrides_give_a_scenario_or_a_param_error(sets, seed):
    sc = _check(lambda: load_scenario(None, overrides=tuple(sets), seed=seed))
    if sc is not None and seed is not None:
        assert sc.seed == seed
