"""Swept parameters: the keys and values of ``--param KEY=SPEC``.

A key is a dotted config key (or a short name from :data:`ALIASES`), checked against the config
schema; a SPEC is a ``start:stop:count`` range or a comma list of TOML values
(:func:`parse_values`). :func:`toml_value` writes a value back as the TOML text of a case's
override.
"""

from __future__ import annotations

import json
import math
import sys
from typing import Any

import numpy as np
from pydantic import BaseModel

from ..config import ConfigError, ModelConfig

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: short names accepted for --param keys -> the dotted config key
ALIASES = {"speed_kmh": "simulation.speed_kmh"}
#: a range's values are rounded to this many significant digits: 0.1:0.8:8 gives 0.3, not
#: numpy's 0.30000000000000004, so the value in the table is the one written on the command line
RANGE_DIGITS = 12


def canonical_key(key: str) -> str:
    """The dotted config key of a --param key (``speed_kmh`` -> ``simulation.speed_kmh``)."""
    key = key.strip()
    return ALIASES.get(key, key)


def check_key(key: str) -> None:
    """Raise :class:`ConfigError` unless ``key`` names a value of the config schema."""
    if not key:
        raise ConfigError("--param: no key before '=' (give e.g. --param friction.mu=0:0.5:6)")
    parts = key.split(".")
    model: type[BaseModel] = ModelConfig
    for i, part in enumerate(parts):
        fields = model.model_fields
        if part not in fields:
            where = ".".join(parts[:i]) or "the config"
            raise ConfigError(
                f"--param {key}: unknown config key ({where} has no field '{part}'; "
                f"fields: {', '.join(fields)})"
            )
        annotation = fields[part].annotation
        is_section = isinstance(annotation, type) and issubclass(annotation, BaseModel)
        if i == len(parts) - 1:
            if is_section:
                raise ConfigError(
                    f"--param {key}: is a section, not a value (fields: "
                    f"{', '.join(annotation.model_fields)})"
                )
            return
        if not is_section:
            raise ConfigError(f"--param {key}: '{'.'.join(parts[: i + 1])}' is not a section")
        model = annotation


def _toml_scalar(text: str) -> Any:
    """``text`` as a TOML value, or the bare string itself if it is not one."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _linspace(key: str, spec: str) -> list:
    start, stop, count = (_toml_scalar(p.strip()) for p in spec.split(":"))
    if not (
        _is_number(start)
        and _is_number(stop)
        and isinstance(count, int)
        and not isinstance(count, bool)
        and count >= 1
    ):
        raise ConfigError(
            f"--param {key}={spec}: a range is start:stop:count, numbers start and stop and a "
            "whole count >= 1 (e.g. 0.1:0.8:8)"
        )
    values = np.linspace(float(start), float(stop), count)
    if isinstance(start, int) and isinstance(stop, int) and np.all(values == np.round(values)):
        return [int(v) for v in np.round(values)]
    return [float(f"{v:.{RANGE_DIGITS}g}") for v in values]


def parse_values(key: str, spec: str) -> list:
    """The values of a --param SPEC.

    ``start:stop:count`` is ``numpy.linspace(start, stop, count)``, both ends included (whole
    numbers if start and stop are integers and every value is whole; else floats rounded to
    :data:`RANGE_DIGITS` significant digits; a count of 1 gives start). Anything else is a
    comma list of TOML values: numbers, ``true``/``false``, quoted strings, arrays such as
    ``[2],[2,3]``; an item that is not TOML is taken as a bare string, so
    ``opening,closing`` means ``"opening","closing"``.
    """
    spec = spec.strip()
    if not spec:
        raise ConfigError(f"--param {key}=: no values (give start:stop:count or a comma list)")
    try:
        values = tomllib.loads(f"v = [{spec}]")["v"]
    except tomllib.TOMLDecodeError:
        values = None
    if values is None and spec.count(":") == 2:
        values = _linspace(key, spec)
    elif values is None and all(_is_number(_toml_scalar(p.strip())) for p in spec.split(":")):
        raise ConfigError(f"--param {key}={spec}: a range is start:stop:count (e.g. 0.1:0.8:8)")
    elif values is None:
        items = [item.strip() for item in spec.split(",")]
        if any(not item for item in items):
            raise ConfigError(f"--param {key}={spec}: an empty item in the comma list")
        values = [_toml_scalar(item) for item in items]
    if not values:
        raise ConfigError(f"--param {key}={spec}: no values")
    return values


def parse_param(text: str) -> tuple[str, list]:
    """``"KEY=SPEC"`` -> (dotted config key, values); see :func:`parse_values`.

    Raises
    ------
    ConfigError
        One line naming the key or the spec.
    """
    key, sep, spec = text.partition("=")
    if not sep:
        raise ConfigError(
            f"--param {text}: not of the form KEY=SPEC (e.g. friction.mu=0.1:0.8:8 or "
            "speed_kmh=250,300)"
        )
    key = canonical_key(key)
    check_key(key)
    return key, parse_values(key, spec)


def toml_value(value: Any) -> str:
    """A Python value as TOML text that the config loader reads back to the same value."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)  # the shortest text that reads back exactly; valid TOML
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # JSON's escapes are TOML's
    if isinstance(value, list | tuple | np.ndarray):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise ConfigError(f"{value!r}: a {type(value).__name__} cannot be a config value")


def _one_line(exc: Exception) -> str:
    return "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())
