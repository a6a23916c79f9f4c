"""The line as plain data: spans, supports, droppers, design profile, dropper law."""

from .droppers import dropper_force, dropper_stiffness
from .geometry import LineGeometry, line_geometry

__all__ = ["LineGeometry", "dropper_force", "dropper_stiffness", "line_geometry"]
