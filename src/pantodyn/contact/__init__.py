"""Contact laws between pantograph head and contact wire (one interface)."""

from .base import ContactLaw, ContactPoint
from .compatibility import CompatibilityContact, impact_impulse
from .penalty import PenaltyContact

__all__ = [
    "CompatibilityContact",
    "ContactLaw",
    "ContactPoint",
    "PenaltyContact",
    "impact_impulse",
]
