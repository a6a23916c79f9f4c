"""Writing a config as TOML: round trip, one value per line, units and sources in comments."""

from __future__ import annotations

import re
import sys

import pytest
from pydantic import BaseModel

from pantodyn.config import leaf_keys, load_config, to_toml
from pantodyn.config.schema import ModelConfig

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

VALUE_LINE = re.compile(r"^(?P<name>[A-Za-z_][A-Za-z0-9_]*) = (?P<value>.+?)  # (?P<comment>.*)$")


def _field(cfg: BaseModel, dotted: str):
    """(pydantic FieldInfo, value) of a dotted key."""
    *sections, name = dotted.split(".")
    model = cfg
    for s in sections:
        model = getattr(model, s)
    return type(model).model_fields[name], getattr(model, name)


def _round_trip(cfg: ModelConfig, tmp_path) -> ModelConfig:
    path = tmp_path / "written.toml"
    path.write_text(to_toml(cfg), encoding="utf-8")
    return load_config(path)


def test_every_preset_round_trips(preset, tmp_path):
    cfg = load_config(preset)
    back = _round_trip(cfg, tmp_path)
    assert back.model_dump() == cfg.model_dump()
    assert back == cfg


@pytest.mark.parametrize(
    "overrides",
    [
        ["line.spans=3", "analysis.spans=[]", "line.span_length=[55.0, 60.5, 58.25]"],
        {"droppers.axial_rigidity": None, "droppers.tension_stiffness": 1.0e5},
        ["simulation.start_x=12.5", "simulation.end_x=400.0"],
        ["damping.beta=1.2345678901234567e-05", "messenger.tension=16000.000000000002"],
        ["supports.kind='fixed'", "ends.condition='clamped'", "ends.extension=20.0"],
    ],
    ids=["span-list", "tension-stiffness", "optional-set", "float-digits", "literals"],
)
def test_round_trip_with_overrides(overrides, tmp_path):
    cfg = load_config("en50318-2002", overrides)
    back = _round_trip(cfg, tmp_path)
    assert back.model_dump() == cfg.model_dump()


def test_round_trip_of_awkward_text(tmp_path):
    cfg = load_config(
        "chen2017",
        {
            "meta.name": 'quote " backslash \\ tab \t',
            "meta.description": "unicode: é, Ω, 中文, emoji \U0001f600",
            "meta.source": "newline\nand \x7f delete",
        },
    )
    data = cfg.model_dump()
    data["sources"]["line.spans"]["note"] = "two\nlines, with # hash and \"quotes\" and 'ticks'"
    data["sources"]["line.spans"]["source"] = "emoji \U0001f680 in a source"
    cfg = ModelConfig.model_validate(data)
    text = to_toml(cfg)
    assert tomllib.loads(text)  # valid TOML
    back = _round_trip(cfg, tmp_path)
    assert back.model_dump() == cfg.model_dump()


def test_output_is_valid_toml_with_one_table_per_section():
    cfg = load_config("en50318-2002")
    text = to_toml(cfg)
    data = tomllib.loads(text)
    assert set(data) == {n for n in type(cfg).model_fields}
    assert data["line"]["presag"]["midspan"] == cfg.line.presag.midspan
    assert text.startswith("# pantodyn model config")
    headers = re.findall(r"^\[([^\]]+)\]$", text, flags=re.M)
    assert len(headers) == len(set(headers))
    assert "line.presag" in headers and headers[-1] == "sources"


def test_every_value_line_has_its_unit_and_source_in_a_comment(preset):
    cfg = load_config(preset)
    table = None
    seen = []
    for line in to_toml(cfg).splitlines():
        if line.startswith("[") and line.endswith("]"):
            table = line[1:-1]
            continue
        if table is None or table == "sources" or not line or line.startswith("#"):
            continue
        m = VALUE_LINE.match(line)
        assert m, f"value line without a comment: {line!r}"
        key = f"{table}.{m['name']}"
        field, value = _field(cfg, key)
        desc = field.description or ""
        unit = re.match(r"^\[[^\]]+\]", desc)
        if unit:
            assert m["comment"].startswith(unit.group(0) + " "), (key, m["comment"])
        assert desc in m["comment"], key
        note = cfg.sources[key]
        assert f"| {note.confidence}: {note.source}" in m["comment"], key
        assert tomllib.loads(f"v = {m['value']}")["v"] == value, key
        seen.append(key)
    assert seen == leaf_keys(cfg)


def test_unset_optional_values_are_comments_not_values():
    cfg = load_config("en50318-2002")
    assert cfg.droppers.tension_stiffness is None
    text = to_toml(cfg)
    assert re.search(r"^# tension_stiffness is not set \(default\)  # \[N/m\] ", text, re.M)
    assert "tension_stiffness" not in tomllib.loads(text)["droppers"]
    assert "droppers.tension_stiffness" not in leaf_keys(cfg)


def test_sources_table_lists_every_note():
    cfg = load_config("en50318-2002")
    data = tomllib.loads(to_toml(cfg))
    assert set(data["sources"]) == set(cfg.sources)
    for key, note in cfg.sources.items():
        assert data["sources"][key]["confidence"] == note.confidence
        assert data["sources"][key].get("note", "") == note.note


def test_a_config_without_sources_writes_no_sources_table(tmp_path):
    cfg = ModelConfig()
    text = to_toml(cfg)
    assert "[sources]" not in text
    assert _round_trip(cfg, tmp_path) == cfg


def test_leaf_keys_lists_each_value_once_in_schema_order():
    cfg = load_config("chen2017")
    keys = leaf_keys(cfg)
    assert len(keys) == len(set(keys))
    assert keys[0] == "meta.name"
    assert "line.presag.midspan" in keys
    assert keys.index("line.dropper_positions") < keys.index("line.presag.kind")
    assert not any(k.startswith("sources") for k in keys)
    assert "droppers.tension_stiffness" in keys and "droppers.axial_rigidity" not in keys
    assert "simulation.start_x" not in keys  # None: not a value
    for key in keys:
        _, value = _field(cfg, key)
        assert value is not None and not isinstance(value, BaseModel)
