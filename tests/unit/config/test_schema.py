"""The config schema: defaults, cross-field checks, units in the descriptions."""

from __future__ import annotations

import re
import types
import typing

import pytest
from pydantic import BaseModel, ValidationError

from pantodyn.config.schema import (
    Droppers,
    Line,
    Mesh,
    ModelConfig,
    Pantograph,
    Presag,
    Simulation,
    Wire,
)


def _models(root: type[BaseModel] = ModelConfig) -> list[type[BaseModel]]:
    """The root model and every section model reachable from it."""
    seen: list[type[BaseModel]] = []

    def visit(model):
        if model in seen:
            return
        seen.append(model)
        for field in model.model_fields.values():
            for t in _flatten(field.annotation):
                if isinstance(t, type) and issubclass(t, BaseModel):
                    visit(t)

    visit(root)
    return seen


def _flatten(annotation) -> list:
    args = typing.get_args(annotation)
    if not args:
        return [annotation]
    out = [typing.get_origin(annotation)]
    for a in args:
        out += _flatten(a)
    return out


def _is_numeric(annotation) -> bool:
    """float or int somewhere in the annotation (bool excluded)."""
    parts = _flatten(annotation)
    if typing.get_origin(annotation) is typing.Literal:
        return False
    return any(p in (float, int) for p in parts)


def test_defaults_are_valid():
    cfg = ModelConfig()
    assert cfg.line.span_lengths == [55.0] * 10
    assert cfg.droppers.axial_rigidity == 2.0e5
    assert cfg.droppers.tension_stiffness is None
    assert ModelConfig.model_validate(cfg.model_dump()) == cfg


def test_every_numeric_field_states_its_unit():
    """The unit of a number is the bracketed prefix of its description ([-] if none)."""
    bad = []
    for model in _models():
        if model.__name__ == "SourceNote":
            continue
        for name, field in model.model_fields.items():
            if _is_numeric(field.annotation):
                if not re.match(r"^\[[^\]]+\] ", field.description or ""):
                    bad.append(f"{model.__name__}.{name}: {field.description!r}")
    assert bad == []


def test_every_field_has_a_description():
    def is_section(annotation) -> bool:
        return isinstance(annotation, type) and issubclass(annotation, BaseModel)

    bad = [
        f"{m.__name__}.{n}"
        for m in _models()
        if m.__name__ != "SourceNote"
        for n, f in m.model_fields.items()
        if not is_section(f.annotation) and not (f.description or "").strip()
    ]
    assert bad == []


def test_sections_forbid_unknown_fields():
    with pytest.raises(ValidationError, match="extra"):
        ModelConfig.model_validate({"line": {"span": 50.0}})
    with pytest.raises(ValidationError):
        ModelConfig.model_validate({"lines": {}})


def test_assignment_is_validated():
    cfg = ModelConfig()
    with pytest.raises(ValidationError):
        cfg.line.spans = 0
    with pytest.raises(ValidationError):
        cfg.messenger.tension = -1.0


def test_span_length_list_gives_each_span():
    line = Line(spans=3, span_length=[50, 55.5, 60], dropper_positions=[5.0, 45.0])
    assert line.span_lengths == [50.0, 55.5, 60.0]
    assert all(isinstance(s, float) for s in line.span_lengths)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"spans": 2, "span_length": [50.0, 55.0, 60.0]}, "3 values but line.spans = 2"),
        ({"spans": 2, "span_length": [50.0, -1.0]}, "greater than 0"),
        ({"span_length": 0.0}, "must be > 0"),
        ({"span_length": -55.0}, "must be > 0"),
        ({"dropper_positions": [10.0, 10.0]}, "strictly increasing"),
        ({"dropper_positions": [10.0, 5.0]}, "strictly increasing"),
        ({"dropper_positions": [0.0, 5.0]}, "strictly inside"),
        ({"dropper_positions": [5.0, 55.0]}, "strictly inside"),
        ({"spans": 2, "span_length": [60.0, 40.0], "dropper_positions": [5.0, 45.0]}, "(0, 40)"),
        (
            {
                "presag": {"kind": "parabolic", "between": "end-droppers"},
                "dropper_positions": [9.0],
            },
            "at least two droppers",
        ),
        ({"spans": 0}, "greater than or equal to 1"),
        ({"system_height": 0.0}, "greater than 0"),
    ],
)
def test_line_rejects_bad_geometry(kwargs, match):
    with pytest.raises(ValidationError, match=re.escape(match)):
        Line(**kwargs)


def test_line_rejects_a_line_without_droppers():
    with pytest.raises(ValidationError, match="dropper"):
        Line(dropper_positions=[])


def test_presag_rejects_negative_and_unknown():
    with pytest.raises(ValidationError):
        Presag(midspan=-0.01)
    with pytest.raises(ValidationError):
        Presag(kind="circular")
    with pytest.raises(ValidationError):
        Presag(between="masts")


def test_wire_needs_all_values_and_positive_tension():
    with pytest.raises(ValidationError, match="Field required"):
        Wire(tension=1.0, linear_mass=1.0)
    with pytest.raises(ValidationError):
        Wire(tension=0.0, linear_mass=1.0, bending_stiffness=1.0)
    with pytest.raises(ValidationError):
        Wire(tension=1.0, linear_mass=1.0, bending_stiffness=-1.0)
    assert Wire(tension=1.0, linear_mass=1.0, bending_stiffness=0.0).bending_stiffness == 0.0


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"tension_stiffness": 1e5, "axial_rigidity": 2e5}],
    ids=["neither", "both"],
)
def test_droppers_need_exactly_one_stiffness(kwargs):
    with pytest.raises(ValidationError, match="exactly one of tension_stiffness"):
        Droppers(**kwargs)


def test_simulation_integrator_and_hht_alpha_range():
    sim = Simulation()
    # HHT-alpha by default since the fourth session (docs/validation.md: the refinement study)
    assert (sim.integrator, sim.hht_alpha) == ("hht-alpha", -0.05)
    # dt 0.2 ms and h 0.2 m since the speed study (issue 13): the cheapest numerics that meet
    # the accuracy criterion on the EN 50318 presets (docs/performance.md)
    assert (sim.time_step, Mesh().element_length) == (2e-4, 0.2)
    assert Simulation(integrator="hht-alpha", hht_alpha=-1.0 / 3.0).hht_alpha == -1.0 / 3.0
    for bad in (0.01, -0.34):
        with pytest.raises(ValidationError, match="hht_alpha"):
            Simulation(integrator="hht-alpha", hht_alpha=bad)
    with pytest.raises(ValidationError, match="integrator"):
        Simulation(integrator="rk4")


def test_droppers_compression_ratio_is_a_fraction():
    assert Droppers(tension_stiffness=1e5, compression_ratio=1.0).compression_ratio == 1.0
    for bad in (-0.1, 1.5):
        with pytest.raises(ValidationError):
            Droppers(tension_stiffness=1e5, compression_ratio=bad)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"masses": [7.0], "stiffness": [1.0, 2.0], "damping": [1.0]}, "pantograph.stiffness"),
        ({"masses": [7.0], "stiffness": [1.0], "damping": []}, "pantograph.damping"),
        ({"masses": [7.0, 8.0], "stiffness": [1.0, -2.0], "damping": [0, 0]}, ">= 0"),
        ({"uplift_mass": 2}, "pantograph.uplift_mass = 2"),
        ({"uplift_mass": -3}, "pantograph.uplift_mass = -3"),
        ({"aerodynamic": [0.0, 1.0]}, "pantograph.aerodynamic"),
        ({"masses": []}, "at least one mass"),
        ({"masses": [7.0, 0.0]}, "greater than 0"),
    ],
)
def test_pantograph_rejects_inconsistent_lists(kwargs, match):
    with pytest.raises(ValidationError, match=re.escape(match)):
        Pantograph(**kwargs)


def test_pantograph_uplift_mass_may_count_from_either_end():
    assert Pantograph(uplift_mass=0).uplift_mass == 0
    assert Pantograph(uplift_mass=-2).uplift_mass == -2


def test_analysis_spans_are_one_based():
    # whether the spans exist on the line is checked when a run needs the section
    # (tests/unit/test_simulation.py), so that --set line.spans=N works on any preset
    ModelConfig.model_validate({"line": {"spans": 4}, "analysis": {"spans": [1, 4]}})
    with pytest.raises(ValidationError, match=re.escape("greater than or equal to 1")):
        ModelConfig.model_validate({"line": {"spans": 4}, "analysis": {"spans": [0]}})


@pytest.mark.parametrize(
    "data",
    [
        {"messenger": {"tension": float("inf"), "linear_mass": 1.0, "bending_stiffness": 1.0}},
        {"line": {"presag": {"kind": "parabolic", "midspan": float("inf")}}},
        {"damping": {"alpha": float("inf")}},
        {"pantograph": {"stiffness": [float("nan"), 50.0]}},
        {"simulation": {"start_x": float("nan")}},
    ],
    ids=["tension-inf", "presag-inf", "alpha-inf", "pantograph-nan", "start-nan"],
)
def test_non_finite_numbers_are_rejected(data):
    with pytest.raises(ValidationError, match="finite"):
        ModelConfig.model_validate(data)


def test_union_and_optional_annotations_are_seen_by_the_helpers():
    """Self-check of the test helpers above on the trickier annotations."""
    assert _is_numeric(Line.model_fields["span_length"].annotation)
    assert _is_numeric(Droppers.model_fields["tension_stiffness"].annotation)
    assert not _is_numeric(Presag.model_fields["kind"].annotation)
    assert types.UnionType in _flatten(float | None) or typing.Union in _flatten(float | None)
    assert {m.__name__ for m in _models()} >= {"Line", "Presag", "Wire", "Droppers", "SourceNote"}
