"""Write a resolved config as TOML, every value on its own line with unit and source comments."""

from __future__ import annotations

import json
from typing import Any

from pydantic import BaseModel

from .schema import ModelConfig


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(float(value)) if isinstance(value, float) else str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")


def _leaf_items(model: BaseModel, prefix: str):
    """(dotted key, value, description) of leaves; sections are yielded after the leaves."""
    leaves, sections = [], []
    for name, field in type(model).model_fields.items():
        value = getattr(model, name)
        key = f"{prefix}{name}"
        if isinstance(value, BaseModel):
            sections.append((key, value))
        else:
            leaves.append((key, name, value, field.description or ""))
    return leaves, sections


def leaf_keys(cfg: ModelConfig) -> list[str]:
    """Dotted names of every value of a config (sections and `sources` excluded)."""
    out: list[str] = []

    def walk(model: BaseModel, prefix: str) -> None:
        leaves, sections = _leaf_items(model, prefix)
        out.extend(key for key, _, value, _ in leaves if value is not None)
        for key, sub in sections:
            walk(sub, key + ".")

    for name in type(cfg).model_fields:
        if name != "sources":
            value = getattr(cfg, name)
            walk(value, name + ".")
    return out


def to_toml(cfg: ModelConfig) -> str:
    """The full resolved config as commented TOML that :func:`load_config` reads back."""
    lines = [
        "# pantodyn model config (fully resolved: every value the run uses)",
        "# SI units; z up from the contact wire's design height at the supports.",
        "",
    ]
    sources = cfg.sources

    def emit(model: BaseModel, table: str) -> None:
        leaves, sections = _leaf_items(model, table + ".")
        if leaves:
            lines.append(f"[{table}]")
            for key, name, value, desc in leaves:
                if value is None:
                    lines.append(f"# {name} is not set (default)  # {desc}")
                    continue
                comment = desc
                note = sources.get(key)
                if note is not None:
                    comment += f" | {note.confidence}: {note.source}"
                    if note.note:
                        comment += f" ({note.note})"
                lines.append(f"{name} = {_toml_value(value)}  # {comment}".rstrip())
            lines.append("")
        for key, sub in sections:
            emit(sub, key)

    for name in type(cfg).model_fields:
        if name != "sources":
            emit(getattr(cfg, name), name)
    if sources:
        lines.append("# Source and confidence of each value (shown above in the comments too).")
        lines.append("[sources]")
        for key, note in sources.items():
            parts = [
                f"source = {_toml_value(note.source)}",
                f"confidence = {_toml_value(note.confidence)}",
            ]
            if note.note:
                parts.append(f"note = {_toml_value(note.note)}")
            lines.append(f'"{key}" = {{ {", ".join(parts)} }}')
        lines.append("")
    return "\n".join(lines)
