"""Finite-element model of the catenary: beam elements, assembly, statics, modes, damping."""

from .assembly import Mesh, build_mesh
from .model import Catenary, build_catenary
from .statics import StaticsError, StaticState

__all__ = ["Catenary", "Mesh", "StaticState", "StaticsError", "build_catenary", "build_mesh"]
