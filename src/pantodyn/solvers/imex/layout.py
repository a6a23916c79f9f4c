"""The ``direct-imex`` model tuple's entries after the 26 of :mod:`..compiled.layout`, and its
parameters after the 11 there (whose Rayleigh alpha and beta, ``_RA`` and ``_RB``, the
messenger's damping reads)."""

# the droppers' coupling and the messenger's own operators
(
    _KCM_P, _KCM_J, _KCM_V,  # K_cm (m_c, m_m) COO (rows, cols, values): messenger on contact wire
    _KMC_P, _KMC_J, _KMC_V,  # K_mc (m_m, m_c) COO: the contact wire on the messenger
    _ABKMM,                  # K_mm upper band (the messenger's DOFs in their own order)
    _ML,                     # the inverse lumped mass of the messenger's free DOFs [1/kg]
    _BM_P, _BM_J, _BM_V,     # B_m (n_d, m_m) CSR: the droppers' messenger ends
) = range(26, 37)  # fmt: skip
#: the messenger's longest explicit sub-step [s]: a longer piece of a step is sub-cycled
_HSUB = 11
