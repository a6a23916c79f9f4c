"""Pantograph models: the lumped-mass chain."""

from .lumped import LumpedPantograph, lumped_pantograph

__all__ = ["LumpedPantograph", "lumped_pantograph"]
