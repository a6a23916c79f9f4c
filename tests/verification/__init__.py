"""Verification: the FE model against closed forms and convergence orders (docs/verification.md)."""
