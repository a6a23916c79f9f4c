"""Hypothesis strategies: bad configs mutated from every preset, and bad command lines.

A case is a :class:`Case`: the ``pantodyn`` arguments, the files to write first, the fields the
one error line must name (any of them) and the values it must show (any of them), and whether
the input is certainly invalid (``certain``) or only perhaps (a huge or negative number that
some fields accept: then exit 0 is allowed too).

Mutations (each drawn from the raw TOML of a preset, `pantodyn.config.loader.read_source`):
wrong types (text, booleans, tables, lists, nested lists for numbers; numbers for choices),
NaN and +-inf, huge numbers, negative and zero values, empty and nested lists, unknown keys
(through a TOML file and through ``--set``), a required field left out, inconsistent geometry
(droppers outside a span or out of order, analysis spans outside the line or not contiguous,
elements longer than a dropper bay, per-span and per-mass lists of the wrong length, the run's
start and end off the line or reversed), run settings that no run can meet (a time step too
coarse, the speed at or above the wave speed, undamped Lagrange contact, a pantograph that
never touches), broken TOML, and several of these at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from hypothesis import assume
from hypothesis import strategies as st

from pantodyn.config import preset_names
from pantodyn.config.loader import read_source
from pantodyn.sweep.params import toml_value

PRESETS = tuple(preset_names())
RAW = {name: read_source(name)[0] for name in PRESETS}
KMH = 1.0 / 3.6


@dataclass
class Case:
    """argv; the problems, each (fields, values): the line must name one problem's field and
    show one of its values (any, if it has none); certain: invalid for sure (else exit 0 is
    allowed too); files: name -> text, written in the case's folder first."""

    argv: list[str]
    problems: list[tuple[set[str], list[Any]]]
    certain: bool = True
    files: dict[str, str] = field(default_factory=dict)
    label: str = ""


# ------------------------------------------------------------------------------ rendering


def inline(value: Any) -> str:
    """A value as TOML text (inline tables for dicts)."""
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_key(k)} = {inline(v)}" for k, v in value.items()) + " }"
    if isinstance(value, list):
        return "[" + ", ".join(inline(v) for v in value) + "]"
    return toml_value(value)


def _key(key: str) -> str:
    return key if key.replace("_", "").replace("-", "").isalnum() else f'"{key}"'


def to_toml(data: dict) -> str:
    """A raw config mapping (any values) as a TOML document: sections as tables."""
    lines: list[str] = []

    def table(prefix: str, mapping: dict) -> None:
        scalars = {k: v for k, v in mapping.items() if not isinstance(v, dict) or k == "sources"}
        subs = {k: v for k, v in mapping.items() if isinstance(v, dict) and k != "sources"}
        if prefix:
            lines.append(f"[{prefix}]")
        for k, v in scalars.items():
            lines.append(f"{_key(k)} = {inline(v)}")
        for k, v in subs.items():
            table(f"{prefix}.{_key(k)}" if prefix else _key(k), v)

    table("", data)
    return "\n".join(lines) + "\n"


def renderings(value: Any) -> set[str]:
    """How an error line may show a value: repr, str, :g, float forms; list items too."""
    out = {repr(value), str(value)}
    if isinstance(value, bool):
        out |= {"true", "false"} & {str(value).lower()}
    elif isinstance(value, int | float):
        out |= {f"{value:g}", repr(float(value)), f"{float(value):g}"}
        if isinstance(value, float) and value.is_integer() and abs(value) < 1e16:
            out.add(repr(int(value)))
    elif isinstance(value, list):
        out.add(repr([float(v) if _number(v) else v for v in value]))
        for item in value:
            out |= renderings(item)
    elif isinstance(value, dict):
        out.add("{...}")
    elif isinstance(value, str):  # a command-line value: shown as read, or as the number
        try:
            out |= renderings(float(value))
        except ValueError:
            pass
    return out


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


# ------------------------------------------------------------------------------ the leaves


def leaves(data: dict, prefix: str = "") -> list[tuple[str, Any]]:
    """(dotted key, value) of every value of a raw config outside [sources]."""
    out = []
    for k, v in data.items():
        if k == "sources":
            continue
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out += leaves(v, key + ".")
        else:
            out.append((key, v))
    return out


def get(data: dict, key: str) -> Any:
    node: Any = data
    for part in key.split("."):
        node = node[part]
    return node


def put(data: dict, key: str, value: Any) -> dict:
    """A copy of data with key set (sections made as needed)."""
    import copy

    out = copy.deepcopy(data)
    node = out
    parts = key.split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = value
    return out


def drop(data: dict, key: str) -> dict:
    import copy

    out = copy.deepcopy(data)
    node = out
    parts = key.split(".")
    for part in parts[:-1]:
        node = node[part]
    del node[parts[-1]]
    return out


#: fields any text is valid for, and the union float | list of span_length
FREE_TEXT = {"meta.name", "meta.description", "meta.source"}
NOT_FINITE = [math.nan, math.inf, -math.inf]
HUGE = [1e308, -1e308, 1e30, 10**30, -(10**30), 2**63]
TEXT = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_ -", min_size=1, max_size=12).filter(
    lambda s: s.strip() and s.strip() not in ("auto", "nan", "inf", "true", "false")
)


def _wrong_types(value: Any) -> st.SearchStrategy:
    """Values certainly of the wrong type for a field holding ``value``."""
    if isinstance(value, bool):
        return st.sampled_from([1, 0, "yes", 1.5, [], {"on": True}])
    if _number(value):
        return st.one_of(
            TEXT,
            st.sampled_from([True, False, [], [[1.0]], {"x": 1.0}, [1.0, 2.0], "1e3", "5"]),
            st.sampled_from(NOT_FINITE),
        )
    if isinstance(value, str):
        return st.sampled_from([1, 2.5, True, [], ["a"], {"kind": "x"}])
    if isinstance(value, list):
        return st.one_of(
            TEXT,
            st.sampled_from([True, {"x": 1.0}]),
            st.sampled_from(NOT_FINITE).map(lambda x: [x]),
            st.sampled_from([[[1.0]], [["a"]], [True], ["a"], [[]], [{"x": 1}]]),
        )
    return st.nothing()


@st.composite
def wrong_type(draw, raw: dict, base: dict, taken: set[str]) -> tuple[dict, str, Any]:
    """A value of the wrong type for a field of the preset ``base`` not ``taken`` yet."""
    candidates = [(k, v) for k, v in leaves(base) if k not in FREE_TEXT | taken]
    key, value = draw(st.sampled_from(candidates))
    bad = draw(_wrong_types(value))
    if key == "simulation.rk4_substeps" and _number(bad):
        bad = 0  # a whole number is a valid count; 0 is not
    if key == "line.span_length" and isinstance(bad, list) and bad and _number(bad[0]):
        bad = [bad[0]] * 2  # still wrong: a list, but not one per span
    if key == "simulation.rk4_substeps" and isinstance(bad, str):
        bad = bad + "x"  # never 'auto'
    return put(raw, key, bad), key, bad


@st.composite
def odd_number(draw, raw: dict, base: dict, taken: set[str]) -> tuple[dict, str, Any]:
    """A huge, negative or zero number for a numeric field: perhaps valid."""
    candidates = [(k, v) for k, v in leaves(base) if _number(v) and k not in taken]
    key, value = draw(st.sampled_from(candidates))
    bad = draw(
        st.one_of(
            st.sampled_from(HUGE + [0, 0.0, -1, -1.0, -1e-300, 1e-300]),
            st.floats(allow_nan=False, allow_infinity=False, width=64),
            st.integers(min_value=-(2**70), max_value=2**70),
        )
    )
    if isinstance(value, int) and not isinstance(value, bool) and isinstance(bad, float):
        bad = bad if not bad.is_integer() else bad + 0.5  # a whole float is refused anyway
    return put(raw, key, bad), key, bad


# ------------------------------------------------------------------------------ geometry


def _spans(raw: dict) -> int:
    return int(raw["line"]["spans"])


def _span_lengths(raw: dict) -> list[float]:
    s = raw["line"]["span_length"]
    return [float(x) for x in s] if isinstance(s, list) else [float(s)] * _spans(raw)


@st.composite
def bad_geometry(draw, raw: dict) -> tuple[dict, set[str], Any, str]:
    """(raw, fields named, value shown, level): 'schema' (any command) or 'run' (the run's
    checks: check, run)."""
    n = _spans(raw)
    shortest = min(_span_lengths(raw))
    pos = list(raw["line"]["dropper_positions"])
    kind = draw(
        st.sampled_from(
            [
                "dropper-past-span",
                "dropper-at-or-before-mast",
                "droppers-unordered",
                "droppers-empty",
                "span-list-length",
                "span-list-negative",
                "pantograph-list-length",
                "aerodynamic-length",
                "element-longer-than-bay",
                "analysis-outside",
                "analysis-gap",
                "analysis-repeat",
                "line-shorter-than-analysis",
                "start-off-line",
                "end-before-start",
                "step-too-coarse",
                "speed-at-wave-speed",
                "lagrange-undamped",
                "never-touches",
                "uplift-mass",
                "missing-field",
            ]
        )
    )
    if kind == "dropper-past-span":
        x = draw(st.floats(min_value=shortest, max_value=shortest * 10))
        new = sorted([*pos[:-1], x])
        return put(raw, "line.dropper_positions", new), {"line.dropper_positions"}, new, "schema"
    if kind == "dropper-at-or-before-mast":
        x = draw(st.floats(min_value=-shortest, max_value=0.0))
        new = [x, *pos[1:]]
        return put(raw, "line.dropper_positions", new), {"line.dropper_positions"}, new, "schema"
    if kind == "droppers-unordered":
        i = draw(st.integers(0, len(pos) - 2))
        new = list(pos)
        if draw(st.booleans()):
            new[i], new[i + 1] = new[i + 1], new[i]  # swapped
        else:
            new[i + 1] = new[i]  # repeated
        return put(raw, "line.dropper_positions", new), {"line.dropper_positions"}, new, "schema"
    if kind == "droppers-empty":
        return put(raw, "line.dropper_positions", []), {"line.dropper_positions"}, [], "schema"
    if kind == "span-list-length":
        m = draw(st.integers(0, 2 * n + 2).filter(lambda m: m != n))
        new = [shortest] * m
        return put(raw, "line.span_length", new), {"line.span_length", "line.spans"}, new, "schema"
    if kind == "span-list-negative":
        i = draw(st.integers(0, n - 1))
        bad = draw(st.sampled_from([-1.0, 0.0, -55.0, -1e308, -(10**30)]))
        new = [shortest] * n
        new[i] = bad
        return put(raw, "line.span_length", new), {"line.span_length"}, bad, "schema"
    if kind == "pantograph-list-length":
        which = draw(st.sampled_from(["stiffness", "damping", "masses"]))
        m = len(raw["pantograph"]["masses"])
        k = draw(st.integers(0, m + 3).filter(lambda k: k != m))
        new = [1.0] * k
        fields = {f"pantograph.{which}", "pantograph.masses", "pantograph.stiffness"}
        fields |= {"pantograph.damping", "pantograph.uplift_mass"}
        return put(raw, f"pantograph.{which}", new), fields, None, "schema"
    if kind == "aerodynamic-length":
        new = [0.0] * draw(st.sampled_from([0, 1, 2, 4, 7]))
        return put(raw, "pantograph.aerodynamic", new), {"pantograph.aerodynamic"}, new, "schema"
    if kind == "element-longer-than-bay":
        bays = [pos[0], *(b - a for a, b in zip(pos, pos[1:], strict=False)), shortest - pos[-1]]
        h = draw(st.floats(min_value=min(bays) * 1.001, max_value=min(bays) * 3))
        return put(raw, "mesh.element_length", h), {"mesh.element_length"}, h, "schema"
    if kind == "analysis-outside":
        k = draw(st.one_of(st.integers(n + 1, n + 50), st.just(n + 1)))
        return put(raw, "analysis.spans", [k]), {"analysis.spans"}, [k], "run"
    if kind == "analysis-gap":
        if n < 3:
            return put(raw, "analysis.spans", [n + 1]), {"analysis.spans"}, [n + 1], "run"
        new = [1, draw(st.integers(3, n))]
        return put(raw, "analysis.spans", new), {"analysis.spans"}, new, "run"
    if kind == "analysis-repeat":
        k = draw(st.integers(1, n))
        return put(raw, "analysis.spans", [k, k]), {"analysis.spans"}, [k, k], "run"
    if kind == "line-shorter-than-analysis":
        spans = raw["analysis"].get("spans") or []
        assume(spans and max(spans) >= 2)
        m = draw(st.integers(1, max(spans) - 1))
        new = put(raw, "line.spans", m)
        if isinstance(raw["line"]["span_length"], list):
            new = put(new, "line.span_length", raw["line"]["span_length"][:m])
        return new, {"analysis.spans", "line.spans"}, [m, *raw["analysis"]["spans"]], "run"
    if kind == "start-off-line":
        end = sum(_span_lengths(raw)) + float(raw["ends"]["extension"])
        x = draw(
            st.one_of(
                st.floats(min_value=end + 1e-3, max_value=1e12),
                st.floats(min_value=-1e12, max_value=-float(raw["ends"]["extension"]) - 1e-3),
            )
        )
        key = draw(st.sampled_from(["simulation.start_x", "simulation.end_x"]))
        return put(raw, key, x), {key}, x, "run"
    if kind == "end-before-start":
        x = draw(st.floats(min_value=0.0, max_value=sum(_span_lengths(raw)) / 3))
        new = put(put(raw, "simulation.start_x", 2 * x + 1.0), "simulation.end_x", x)
        return new, {"simulation.end_x", "analysis.spans"}, x, "run"
    sim = raw["simulation"]
    v = float(sim["speed_kmh"]) * KMH
    h = float(raw["mesh"]["element_length"])
    if kind == "step-too-coarse":
        floor = h / (10 * v)
        if floor * 1.01 >= 0.01:
            return put(raw, "simulation.time_step", 0.02), {"simulation.time_step"}, 0.02, "schema"
        dt = draw(st.floats(min_value=floor * 1.01, max_value=0.01))
        return put(raw, "simulation.time_step", dt), {"simulation.time_step"}, dt, "run"
    if kind == "speed-at-wave-speed":
        cw = raw["contact_wire"]
        c_kmh = math.sqrt(cw["tension"] / cw["linear_mass"]) * 3.6
        s = draw(st.floats(min_value=c_kmh, max_value=1e6))
        return put(raw, "simulation.speed_kmh", s), {"simulation.speed_kmh"}, s, "run"
    if kind == "lagrange-undamped":
        assume(raw["contact"].get("formulation", "lagrange") == "lagrange")
        assume(h / (v * float(sim["time_step"])) < 20)  # the guard's measured floor
        if draw(st.booleans()):
            a = draw(st.floats(min_value=-0.0499, max_value=0.0))
            new = put(put(raw, "simulation.integrator", "hht-alpha"), "simulation.hht_alpha", a)
            return new, {"simulation.hht_alpha"}, a, "run"
        g = draw(st.floats(min_value=0.5, max_value=0.5499))
        new = put(put(raw, "simulation.integrator", "newmark"), "simulation.newmark_gamma", g)
        return new, {"simulation.newmark_gamma"}, g, "run"
    if kind == "never-touches":
        c = -float(raw["pantograph"]["static_uplift_force"]) - draw(st.floats(0.0, 1e6))
        new = put(raw, "pantograph.aerodynamic", [0.0, 0.0, c])
        return new, {"pantograph.aerodynamic"}, c, "run"
    if kind == "uplift-mass":
        m = len(raw["pantograph"]["masses"])
        k = draw(st.one_of(st.integers(m, m + 100), st.integers(-m - 100, -m - 1)))
        return put(raw, "pantograph.uplift_mass", k), {"pantograph.uplift_mass"}, k, "schema"
    # missing-field: a required value of a wire left out of the file
    key = draw(
        st.sampled_from(
            [
                f"{w}.{f}"
                for w in ("messenger", "contact_wire")
                for f in ("tension", "linear_mass", "bending_stiffness")
            ]
        )
    )
    return drop(raw, key), {key}, None, "schema"


@st.composite
def unknown_key(draw, raw: dict) -> tuple[dict, str]:
    sections = [k for k, v in raw.items() if isinstance(v, dict) and k != "sources"]
    sections += ["line.presag", "pantograph.frame", ""]
    section = draw(st.sampled_from(sections))
    word = draw(st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=2, max_size=10))
    key = f"{section}.x_{word}" if section else f"x_{word}"
    return put(raw, key, draw(st.sampled_from([1, 1.5, "a", [1], True]))), key


# ------------------------------------------------------------------------------ a whole case


def diff_overrides(base: dict, new: dict, prefix: str = "") -> list[str] | None:
    """``--set`` items that turn base into new, or None if new lacks a key of base."""
    out: list[str] = []
    for k, v in new.items():
        key = f"{prefix}{k}"
        if k not in base:
            out.append(f"{key}={inline(v)}")
        elif isinstance(v, dict) and isinstance(base[k], dict):
            sub = diff_overrides(base[k], v, key + ".")
            if sub is None:
                return None
            out += sub
        elif v != base[k] or type(v) is not type(base[k]) or _nan(v):
            out.append(f"{key}={inline(v)}")
    if any(k not in new for k in base):
        return None
    return out


def _nan(v: Any) -> bool:
    return isinstance(v, float) and math.isnan(v)


SCHEMA_COMMANDS = ("show", "check", "run", "statics", "modes", "frame", "validate")
RUN_COMMANDS = ("check", "run")


@st.composite
def config_case(draw, commands_schema=SCHEMA_COMMANDS, commands_run=RUN_COMMANDS) -> Case:
    """A preset with one to three mutations, as a TOML file or as --set items."""
    name = draw(st.sampled_from(PRESETS))
    raw = RAW[name]
    problems: list[tuple[set[str], list[Any]]] = []
    certain, level, labels = False, "run", []
    taken: set[str] = set()
    if draw(st.booleans()):
        raw, named, value, lvl = draw(bad_geometry(raw))
        taken = {item.split("=", 1)[0] for item in diff_overrides(RAW[name], raw) or []}
        problems.append((named, [] if value is None else [value]))
        certain, level = True, lvl
        labels.append("geometry")
    extra = draw(st.integers(0 if labels else 1, 2))
    for _ in range(extra):
        kind = draw(st.sampled_from(["wrong-type", "unknown-key", "odd-number"]))
        labels.append(kind)
        if kind == "wrong-type":
            raw, key, value = draw(wrong_type(raw, RAW[name], taken))
            taken.add(key)
            problems.append(({key}, [value]))
            certain, level = True, "schema"
        elif kind == "unknown-key":
            raw, key = draw(unknown_key(raw))
            problems.append(({key}, []))
            certain, level = True, "schema"
        else:
            raw, key, value = draw(odd_number(raw, RAW[name], taken))
            taken.add(key)
            problems.append(({key, key.rsplit(".", 1)[0] + "."}, [value]))
    overrides = diff_overrides(RAW[name], raw)
    use_file = overrides is None or draw(st.booleans())
    commands = commands_schema if level == "schema" else commands_run
    command = draw(st.sampled_from(commands))
    if use_file:
        target, files = "case.toml", {"case.toml": to_toml(raw)}
    else:
        target, files = name, {}
    argv = [command, target]
    for item in [] if use_file else overrides:
        argv += ["--set", item]
    if command in ("run", "validate", "check"):
        argv.append("--quiet")
    if command in ("run", "validate"):
        argv += ["-o", "out"]
    label = f"{name}: {' + '.join(labels)} ({'file' if use_file else '--set'})"
    return Case(argv, problems, certain, files, label)
