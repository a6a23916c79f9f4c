"""The line's geometry as plain data, computed from the design config; knows nothing of FE.

Coordinates: x along the line from the first support [m]; z up from the contact wire's design
height at the supports [m]. The messenger's design height at the supports is the system height.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config.schema import Line, ModelConfig


@dataclass(frozen=True)
class LineGeometry:
    """Positions along the line and the design profile of the contact wire.

    Attributes
    ----------
    support_x : (n_spans + 1,) array [m] — mast positions
    dropper_x : (n_droppers,) array [m] — dropper positions, all spans in order
    dropper_span : (n_droppers,) int array — span index of each dropper
    x_start, x_end : float [m] — anchor points of both wires (ends of the FE model)
    system_height : float [m] — messenger above contact wire at the supports
    dropper_design_z : (n_droppers,) array [m] — design contact-wire height at each dropper
    """

    support_x: np.ndarray
    dropper_x: np.ndarray
    dropper_span: np.ndarray
    x_start: float
    x_end: float
    system_height: float
    dropper_design_z: np.ndarray
    span_presag: tuple[tuple[float, float, float], ...]

    @property
    def n_spans(self) -> int:
        return len(self.support_x) - 1

    @property
    def length(self) -> float:
        """[m] distance between the anchor points."""
        return self.x_end - self.x_start

    def design_contact_wire_z(self, x) -> np.ndarray:
        """[m] design height of the contact wire at x (0 at supports, minus the pre-sag)."""
        x = np.asarray(x, dtype=float)
        z = np.zeros_like(x)
        for a, b, sag in self.span_presag:
            inside = (x > a) & (x < b)
            s = (x[inside] - a) / (b - a)
            z[inside] = -4.0 * sag * s * (1.0 - s)
        return z


def _presag_pieces(line: Line, support_x: np.ndarray) -> tuple[tuple[float, float, float], ...]:
    if line.presag.kind == "none" or line.presag.midspan == 0.0:
        return ()
    pieces = []
    for i in range(len(support_x) - 1):
        x0 = support_x[i]
        if line.presag.between == "supports":
            a, b = x0, support_x[i + 1]
        else:
            a, b = x0 + line.dropper_positions[0], x0 + line.dropper_positions[-1]
        pieces.append((float(a), float(b), float(line.presag.midspan)))
    return tuple(pieces)


def line_geometry(cfg: ModelConfig) -> LineGeometry:
    """Positions of masts, droppers and anchors, and the design profile, from a config."""
    line = cfg.line
    support_x = np.concatenate([[0.0], np.cumsum(line.span_lengths)])
    rel = np.asarray(line.dropper_positions, dtype=float)
    dropper_x = (support_x[:-1, None] + rel[None, :]).ravel()
    dropper_span = np.repeat(np.arange(line.spans), len(rel))
    pieces = _presag_pieces(line, support_x)
    geom = LineGeometry(
        support_x=support_x,
        dropper_x=dropper_x,
        dropper_span=dropper_span,
        x_start=float(support_x[0] - cfg.ends.extension),
        x_end=float(support_x[-1] + cfg.ends.extension),
        system_height=float(line.system_height),
        dropper_design_z=np.zeros(0),
        span_presag=pieces,
    )
    object.__setattr__(geom, "dropper_design_z", geom.design_contact_wire_z(dropper_x))
    return geom
