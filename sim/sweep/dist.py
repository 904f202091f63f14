"""``--vary KEY=DIST`` distributions and the deterministic plan of a sweep's runs.

DIST is one of ``uniform:LO:HI``, ``normal:MEAN:STD`` or ``choice:A,B,...``
(each choice parsed as a TOML value: ``choice:none,light`` gives strings,
``choice:4,6,8`` integers).  Every distribution is checked against the
scenario key it varies (type and allowed range) before any run starts.

Run ``i`` of a sweep with seed ``S`` draws from its own generator,
``numpy.random.default_rng(SeedSequence(S, spawn_key=(i,)))``: first the run's
scenario seed, then one value per ``--vary`` in the order given.  Run ``i`` is
therefore the same whatever the number of runs, and can be flown alone with
``autoland run SCENARIO --seed SEED --set KEY=VALUE ...`` from its row.
"""
from __future__ import annotations

import json
import math
import typing
from dataclasses import dataclass, fields, is_dataclass
from pathlib import Path

import numpy as np

from sim.params import ParamError
from sim.scenario import Scenario, _parse_value, load_scenario

SCENARIO_SEED_HI = 2**63 - 1   # exclusive upper bound of a drawn scenario seed (Scenario.seed allows 0 .. 2**63-1)
NORMAL_MAX_REDRAWS = 1000      # a normal draw outside the key's range is drawn again, at most this many times


def _key_field(key: str, *, flag: str = "--vary"):
    """(type, metadata) of a dotted scenario key, or a ParamError naming the allowed keys."""
    cls, meta, tp = Scenario, None, None
    parts = key.split(".")
    for n, part in enumerate(parts):
        hints = typing.get_type_hints(cls)
        known = {f.name: f for f in fields(cls)}
        if part not in known:
            where = ".".join(parts[:n]) or "the scenario"
            raise ParamError(f"{flag} {key}: unknown key; allowed keys in {where} are {', '.join(sorted(known))} "
                             f"(autoland describe lists them all)")
        tp, meta = hints[part], known[part].metadata
        if is_dataclass(tp):
            if n == len(parts) - 1:
                raise ParamError(f"{flag} {key}: is a table, not a value; vary one of its keys, e.g. {key}."
                                 f"{fields(tp)[0].name}")
            cls = tp
        elif n != len(parts) - 1:
            raise ParamError(f"{flag} {key}: {part!r} is a value, not a table")
    return tp, meta


@dataclass(frozen=True)
class Uniform:
    lo: float
    hi: float

    def draw(self, rng: np.random.Generator, *, meta: dict) -> float:
        return float(rng.uniform(self.lo, self.hi))

    def text(self) -> str:
        return f"uniform:{self.lo!r}:{self.hi!r}"


@dataclass(frozen=True)
class Normal:
    mean: float
    std: float

    def draw(self, rng: np.random.Generator, *, meta: dict) -> float:
        """A normal draw, truncated to the key's allowed range by drawing again."""
        lo = -math.inf if meta["lo"] is None else meta["lo"]
        hi = math.inf if meta["hi"] is None else meta["hi"]
        for _ in range(NORMAL_MAX_REDRAWS):
            value = float(rng.normal(self.mean, self.std))
            if lo <= value <= hi:
                return value
        raise ParamError(f"normal:{self.mean}:{self.std} almost never falls inside {lo} .. {hi}; "
                         f"move the mean inside the key's range")

    def text(self) -> str:
        return f"normal:{self.mean!r}:{self.std!r}"


@dataclass(frozen=True)
class Choice:
    values: tuple

    def draw(self, rng: np.random.Generator, *, meta: dict):
        return self.values[int(rng.integers(0, len(self.values)))]

    def text(self) -> str:
        return "choice:" + ",".join(toml_literal(v) for v in self.values)


@dataclass(frozen=True)
class Vary:
    """One ``--vary KEY=DIST``: the key, its distribution and the key's parameter metadata."""

    key: str
    dist: Uniform | Normal | Choice
    meta: dict

    def text(self) -> str:
        return f"{self.key}={self.dist.text()}"


def toml_literal(value) -> str:
    """``value`` as a TOML literal that :func:`sim.scenario.load_scenario` parses back to the same value."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, str):
        return json.dumps(value)
    raise ParamError(f"cannot write {value!r} as a scenario value; use a number, a string or true/false")


def _number(text: str, *, what: str, spec: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ParamError(f"--vary {spec}: {what} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ParamError(f"--vary {spec}: {what} must be finite, found {text!r}")
    return value


def parse_vary(spec: str, *, scenario_path: str | Path | None, base_overrides: tuple[str, ...] = ()) -> Vary:
    """Parse and validate one ``KEY=DIST``; a ParamError says what is wrong and how to write it."""
    if "=" not in spec:
        raise ParamError(f"--vary {spec!r}: expected KEY=DIST, e.g. wind.speed_mps=uniform:0:6, "
                         f"initial.lateral_offset_m=normal:0:5 or wind.turbulence=choice:none,light")
    key, text = (s.strip() for s in spec.split("=", 1))
    tp, meta = _key_field(key)
    kind, _, rest = text.partition(":")
    if kind in ("uniform", "normal"):
        parts = rest.split(":")
        if len(parts) != 2:
            example = "uniform:-20:20" if kind == "uniform" else "normal:0:5"
            raise ParamError(f"--vary {spec}: {kind} takes two numbers, e.g. {key}={example}")
        if tp is not float:
            raise ParamError(f"--vary {spec}: {key} takes {getattr(tp, '__name__', tp)} values, not a continuous "
                             f"range; use choice:A,B,... instead")
        a = _number(parts[0], what="LO" if kind == "uniform" else "MEAN", spec=spec)
        b = _number(parts[1], what="HI" if kind == "uniform" else "STD", spec=spec)
        if kind == "uniform":
            if not a < b:
                raise ParamError(f"--vary {spec}: uniform needs LO < HI")
            dist = Uniform(a, b)
            probes = (a, b)
        else:
            if not b > 0.0:
                raise ParamError(f"--vary {spec}: normal needs a positive STD")
            dist = Normal(a, b)
            probes = (a,)
    elif kind == "choice":
        items = [s.strip() for s in rest.split(",")]
        if not rest or not all(items):
            raise ParamError(f"--vary {spec}: choice takes a comma-separated list, e.g. "
                             f"wind.turbulence=choice:none,light,moderate")
        values = tuple(_parse_value(s) for s in items)
        dist = Choice(values)
        probes = values
    else:
        raise ParamError(f"--vary {spec}: unknown distribution {kind!r}; use uniform:LO:HI, normal:MEAN:STD "
                         f"or choice:A,B,...")
    for probe in probes:  # every bound / choice must be a value the scenario accepts
        try:
            load_scenario(scenario_path, overrides=(*base_overrides, f"{key}={toml_literal(probe)}"))
        except ParamError as exc:
            raise ParamError(f"--vary {spec}: {exc}") from None
    return Vary(key=key, dist=dist, meta=dict(meta))


@dataclass(frozen=True)
class PlannedRun:
    """What run ``index`` of a sweep flies: its scenario seed and the drawn values, in --vary order."""

    index: int
    seed: int
    values: tuple[tuple[str, object], ...]

    @property
    def run_id(self) -> str:
        return f"{self.index:05d}"

    @property
    def overrides(self) -> tuple[str, ...]:
        return tuple(f"{k}={toml_literal(v)}" for k, v in self.values)


def plan_run(*, sweep_seed: int, index: int, varies: tuple[Vary, ...]) -> PlannedRun:
    """Run ``index``'s seed and draws, from the sweep seed alone (independent of the number of runs)."""
    rng = np.random.default_rng(np.random.SeedSequence(sweep_seed, spawn_key=(index,)))
    seed = int(rng.integers(0, SCENARIO_SEED_HI))
    values = tuple((v.key, v.dist.draw(rng, meta=v.meta)) for v in varies)
    return PlannedRun(index=index, seed=seed, values=values)
