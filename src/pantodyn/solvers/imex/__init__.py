"""``direct-imex``: a partitioned implicit-explicit step (docs/imex.md). The contact wire is
integrated as by ``direct-newmark`` (Newmark or HHT-alpha, consistent mass, compatibility
contact by a Lagrange multiplier, steps cut at node crossings, contact loss and regain, slack
droppers by Woodbury) on its own DOFs; the messenger explicitly (Newmark beta = 0, gamma = 1/2)
on its lumped mass, sub-cycled; the droppers couple them (a node partition: Belytschko &
Mullen 1978, Hughes & Liu 1978). The time loop and the steps are the compiled ones
(:mod:`pantodyn.solvers.compiled`), compiled for this solver's state
(:mod:`pantodyn.solvers.compiled.state`); :mod:`.messenger` is the messenger's side."""
