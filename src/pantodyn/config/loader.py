"""Load a model config from a preset name or a TOML file, with ``a.b=value`` overrides."""

from __future__ import annotations

import re
import sys
from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any, get_args, get_origin

from pydantic import BaseModel, ValidationError

from .schema import ModelConfig

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


class ConfigError(ValueError):
    """A config that cannot be used; the message is one line per problem, for the user."""


def preset_names() -> list[str]:
    """Names of the built-in presets."""
    folder = resources.files("pantodyn.config") / "presets"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def _preset_text(name: str) -> str:
    return (resources.files("pantodyn.config") / "presets" / f"{name}.toml").read_text("utf-8")


def _presets_folder() -> Path:
    return Path(str(resources.files("pantodyn.config") / "presets"))


def _read_one(path_or_preset: str | Path) -> tuple[dict[str, Any], str, Path | None]:
    """Raw TOML mapping of one preset or file (its ``base`` not resolved), its label, and the
    folder a relative ``base`` in it is resolved against."""
    text_path = Path(path_or_preset)
    name = str(path_or_preset)
    if name in preset_names():
        text, label, folder = _preset_text(name), f"preset {name}", _presets_folder()
    elif text_path.is_file():
        label, folder = str(text_path), text_path.absolute().parent
        try:
            text = text_path.read_text("utf-8")
        except UnicodeDecodeError as exc:
            raise ConfigError(f"config: {label} is not UTF-8 text (byte {exc.start})") from None
        except OSError as exc:
            raise ConfigError(f"config: {label} cannot be read: {exc.strerror}") from None
    else:
        raise ConfigError(
            f"config: '{name}' is neither a preset ({', '.join(preset_names())}) nor a file"
        )
    try:
        return tomllib.loads(text), label, folder
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config: {label} is not valid TOML: {exc}") from None


def _leaf_paths(node: Mapping[str, Any], prefix: str = "") -> list[str]:
    """Dotted keys of the values (non-table entries) of a raw mapping, ``sources`` excluded."""
    out: list[str] = []
    for key, value in node.items():
        if not prefix and key == "sources":
            continue
        if isinstance(value, Mapping):
            out += _leaf_paths(value, f"{prefix}{key}.")
        else:
            out.append(f"{prefix}{key}")
    return out


def _deep_merge(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    """``top`` over ``base``, tables merged key by key; new dicts, neither input changed."""
    out = {k: _deep_merge(v, {}) if isinstance(v, Mapping) else v for k, v in base.items()}
    for key, value in top.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = _deep_merge(value, {}) if isinstance(value, Mapping) else value
    return out


def merge_mappings(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    """A config's raw mapping ``top`` deep-merged over its base's: tables merged key by key
    (recursively), any other value of ``top`` (a number, string, list, ...) replacing the
    base's. Neither input is changed.

    ``sources`` merges the same way: each entry (a dotted key's ``{source, confidence,
    note}``) is one whole, so ``top``'s entry replaces the base's; and the base's entry for a
    value that ``top`` sets is dropped, since it describes the base's value, not this one
    (``top`` names its own source, or the value has none).
    """
    values = {k: v for k, v in top.items() if k != "sources"}
    out = _deep_merge({k: v for k, v in base.items() if k != "sources"}, values)
    base_sources, top_sources = base.get("sources", {}), top.get("sources", {})
    if not (isinstance(base_sources, Mapping) and isinstance(top_sources, Mapping)):
        # one of them is not a table: the schema reports it
        out["sources"] = top_sources if "sources" in top else base_sources
        return out
    replaced = set(_leaf_paths(values))
    sources = {k: v for k, v in base_sources.items() if k not in replaced}
    sources.update(top_sources)
    if sources or "sources" in base or "sources" in top:
        out["sources"] = _deep_merge(sources, {})
    return out


def _resolve_base(
    data: dict[str, Any], label: str, folder: Path | None, chain: tuple[str, ...]
) -> dict[str, Any]:
    """``data`` over its ``base`` (recursively): the mapping the file stands for."""
    if "base" not in data:
        return data
    value = data["base"]
    top = {k: v for k, v in data.items() if k != "base"}
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(
            f"base = {_shown(value)} in {label}: must be a preset name "
            f"({', '.join(preset_names())}) or the path of a TOML file"
        )
    if value in preset_names():
        ident = f"preset {value}"
        target: str | Path = value
    else:
        path = Path(value).expanduser()
        if not path.is_absolute() and folder is not None:
            path = folder / path
        if not path.is_file():
            raise ConfigError(
                f"base = {value!r} in {label}: neither a preset ({', '.join(preset_names())}) "
                f"nor a file (looked for {path})"
            )
        ident = str(path.resolve())
        target = path
    if ident in chain:
        loop = " -> ".join([*chain[chain.index(ident) :], ident])
        raise ConfigError(f"base = {value!r} in {label}: the bases form a cycle ({loop})")
    raw, base_label, base_folder = _read_one(target)
    resolved = _resolve_base(raw, base_label, base_folder, (*chain, ident))
    return merge_mappings(resolved, top)


def _identity(path_or_preset: str | Path) -> str:
    name = str(path_or_preset)
    return f"preset {name}" if name in preset_names() else str(Path(name).resolve())


def read_source(path_or_preset: str | Path) -> tuple[dict[str, Any], str]:
    """Raw TOML mapping of a preset or file, and a label saying where it came from.

    A top-level ``base = "<preset name or TOML path>"`` builds the file on another config:
    the base's mapping (its own ``base`` resolved first) with this file's values deep-merged
    over it (:func:`merge_mappings`); a relative path is taken from the file's folder. The
    mapping returned is the resolved one, without ``base``.
    """
    data, label, folder = _read_one(path_or_preset)
    return _resolve_base(data, label, folder, (_identity(path_or_preset),)), label


def _parse_value(text: str) -> Any:
    """A --set value in TOML syntax (number, bool, list, quoted string); else a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_overrides(items: Iterable[str] | Mapping[str, Any] | None) -> dict[str, Any]:
    """``["a.b=1", ...]`` or ``{"a.b": 1}`` -> ``{"a.b": value}``."""
    if items is None:
        return {}
    if isinstance(items, Mapping):
        return dict(items)
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set: '{item}' is not of the form section.key=value")
        out[key.strip()] = _parse_value(value.strip())
    return out


def _apply(data: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    node: Any = data
    model: type[BaseModel] | None = ModelConfig
    for i, part in enumerate(parts):
        is_last = i == len(parts) - 1
        if model is not None and part not in model.model_fields:
            where = ".".join(parts[:i]) or "the config"
            allowed = ", ".join(model.model_fields)
            raise ConfigError(
                f"--set {key}={value!r}: {where} has no field '{part}' (fields: {allowed})"
            )
        if is_last:
            node[part] = value
            return
        annotation = model.model_fields[part].annotation if model is not None else None
        model = (
            annotation
            if isinstance(annotation, type) and issubclass(annotation, BaseModel)
            else None
        )
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ConfigError(f"--set {key}: '{'.'.join(parts[: i + 1])}' is not a section")


#: pydantic's name for one member of a union in an error's location ("float",
#: "list[constrained-float]", "literal['auto']", ...): not a field, left out of the name shown
_UNION_MEMBER = re.compile(
    r"^(float|int|str|bool|none|list\[.*\]|dict\[.*\]|constrained-[\w-]+|literal\[.*\]|"
    r"function-[\w-]+\[.*\]|nullable\[.*\])$"
)
#: error types that only say the input is of another member's type (a union's other choice)
_MISMATCH = {
    "float_type",
    "int_type",
    "bool_type",
    "string_type",
    "list_type",
    "dict_type",
    "model_type",
    "literal_error",
}
#: problems shown in full on the one line; the rest are named
_SHOWN = 3


def _split_loc(loc: tuple) -> tuple[str, str | None, str]:
    """(dotted field name, union member or None, location inside the member) of an error."""
    head: list[str] = []
    rest: list[str] = []
    member = None
    for i, part in enumerate(loc):
        target = rest if member is not None else head
        if isinstance(part, int):
            target.append(f"[{part}]")
            continue
        is_key = i == 1 and loc[0] == "sources"  # a dotted key of [sources], not a field
        if member is None and not is_key and _UNION_MEMBER.match(part):
            member = part
            continue
        if is_key and "." in part:
            part = f'"{part}"'
        target.append(part if i == 0 else f".{part}")
    return "".join(head), member, "".join(rest)


def _shown(value: Any) -> str:
    if isinstance(value, dict):
        return "{...}"
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _model_at(loc: tuple) -> type[BaseModel] | None:
    """The config section (model class) at a location, or None where it is not one."""
    model: Any = ModelConfig
    for part in loc:
        if isinstance(model, type) and issubclass(model, BaseModel):
            field = model.model_fields.get(part) if isinstance(part, str) else None
            if field is None:
                return None
            model = field.annotation
        elif get_origin(model) in (dict, list):  # [sources] keys, list items
            model = get_args(model)[-1]
        else:
            return None
    return model if isinstance(model, type) and issubclass(model, BaseModel) else None


def _describe(err: dict) -> str:
    """One problem: the field, the value given, what is allowed."""
    loc = tuple(err["loc"])
    name, _, inside = _split_loc(loc)
    name += inside
    msg = err["msg"].removeprefix("Value error, ")
    value = err.get("input")
    if err["type"] == "extra_forbidden":
        parent = _model_at(loc[:-1])
        allowed = f" ({', '.join(parent.model_fields)})" if parent is not None else ""
        where = "section" if len(loc) == 1 else "field"
        return f"{name} = {_shown(value)}: unknown {where}{allowed}"
    if err["type"] == "missing":
        parent = _model_at(loc[:-1])
        field = parent.model_fields.get(loc[-1]) if parent is not None else None
        what = f" ({field.description})" if field is not None and field.description else ""
        return f"{name}: required field is missing{what}"
    if err["type"] == "value_error" and isinstance(value, dict) or not name:
        # a check across fields: its message names the fields and their values itself, as
        # they are named in [pantograph]; in a train's own model list, where they are
        own = re.match(r"train\.pantographs\[\d+\]", name)
        if own and msg.startswith("pantograph."):
            msg = own.group(0) + msg.removeprefix("pantograph")
        return msg
    if err["type"] in ("model_type", "dict_type", "model_attributes_type"):
        section = _model_at(loc)
        fields = f" of fields ({', '.join(section.model_fields)})" if section is not None else ""
        msg = f"must be a table{fields}"
    elif err["type"] == "bool_type":
        msg += " (true or false, unquoted)"
    elif err["type"] in _MISMATCH:
        msg += _limits(loc)
    return f"{name} = {_shown(value)}: {msg}"


def _limits(loc: tuple) -> str:
    """' (>= 1, <= 1000)': the bounds of the field at loc, for a message on its type."""
    parent = _model_at(loc[:-1])
    field = parent.model_fields.get(loc[-1]) if parent is not None else None
    if field is None:
        return ""
    signs = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}
    bounds = [
        f"{signs[k]} {getattr(m, k):g}"
        for m in field.metadata
        for k in signs
        if getattr(m, k, None) is not None
    ]
    return f" ({', '.join(bounds)})" if bounds else ""


def _merge_union(errors: list[dict]) -> dict:
    """The members' errors of one union field as one: the member the input was meant for
    (an error inside it, or a constraint rather than a type mismatch), the others as
    alternatives."""
    inside = [e for e in errors if _split_loc(tuple(e["loc"]))[2]]
    if inside:
        return inside[0]
    meant = [e for e in errors if e["type"] not in _MISMATCH] or errors
    chosen = dict(meant[0])
    others = [e["msg"].removeprefix("Input should be ") for e in errors if e is not meant[0]]
    if others:
        chosen["msg"] = "; or ".join([chosen["msg"], *others])
    return chosen


def format_validation_error(exc: ValidationError) -> str:
    """Every problem on one line: field, value given, what is allowed (the first few in full,
    the others named)."""
    problems: list[dict] = []
    unions: dict[str, list[dict]] = {}
    for err in exc.errors():
        name, member, _ = _split_loc(tuple(err["loc"]))
        if member is None:
            problems.append(err)
            continue
        if name not in unions:
            unions[name] = []
            problems.append({"union": name})
        unions[name].append(err)
    problems = [_merge_union(unions[p["union"]]) if "union" in p else p for p in problems]
    parts = [_describe(p) for p in problems[:_SHOWN]]
    line = "config error: " + "; ".join(parts)
    if len(problems) > _SHOWN:
        more = [_split_loc(tuple(p["loc"]))[0] or "config" for p in problems[_SHOWN:]]
        line += f" (and {len(more)} more: {', '.join(more)})"
    return " ".join(line.split())  # one line, whatever the messages hold


def config_from_dict(data: Mapping[str, Any]) -> ModelConfig:
    """Validate a raw mapping; raise :class:`ConfigError` with readable lines."""
    try:
        return ModelConfig.model_validate(dict(data))
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc)) from None


def load_config(
    path_or_preset: str | Path | ModelConfig,
    overrides: Iterable[str] | Mapping[str, Any] | None = None,
) -> ModelConfig:
    """Load and validate a model config.

    Parameters
    ----------
    path_or_preset : str or Path or ModelConfig
        A built-in preset name (see :func:`preset_names`), a TOML file, or an existing config.
    overrides : list of "section.key=value" strings, or mapping of dotted key -> value
        Values applied on top of the file before validation.

    Raises
    ------
    ConfigError
        For an unknown preset or file, bad TOML or a value the schema rejects.
    """
    if isinstance(path_or_preset, ModelConfig):
        data = path_or_preset.model_dump()
    else:
        data, _ = read_source(path_or_preset)
    for key, value in parse_overrides(overrides).items():
        _apply(data, key, value)
        if not isinstance(value, Mapping):
            # the preset's source no longer describes this value: say where it came from
            sources = data.setdefault("sources", {})
            if not isinstance(sources, dict):
                continue  # not a table: the schema reports it
            sources[key] = {
                "source": f"override {key} = {value!r}",
                "confidence": "choice",
            }
    return config_from_dict(data)
