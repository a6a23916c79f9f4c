"""Linear algebra the contact laws and the solvers share: low-rank terms on a constant system
(Woodbury) and banded / sparse solves of the structure."""
