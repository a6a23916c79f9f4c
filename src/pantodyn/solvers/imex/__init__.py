"""Prototype: a partitioned implicit-explicit (IMEX) step. The contact wire is integrated as
by the compiled direct-newmark loop (HHT-alpha, consistent mass, Lagrange contact, cut steps,
events, slack droppers) on its own DOFs; the messenger explicitly (Newmark beta = 0,
gamma = 1/2) with a lumped mass; the droppers couple them (node partition: Belytschko &
Mullen 1978, Hughes & Liu 1978)."""
