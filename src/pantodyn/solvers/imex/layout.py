"""The IMEX model tuple's extra entries (after the 26 of compiled.layout) and params."""
# the messenger's coupling and own operators
(
    _KCM_P, _KCM_J, _KCM_V,  # K_cm (m_c, m_m) COO (rows, cols, values): the droppers' messenger ends on the contact wire
    _KMC_P, _KMC_J, _KMC_V,  # K_mc (m_m, m_c) COO
    _ABKMM,                  # K_mm upper band (messenger-local order)
    _ML,                     # lumped mass of the messenger's free DOFs
    _BM_P, _BM_J, _BM_V,     # B_m (n_d, m_m) CSR: the droppers' messenger ends
) = range(26, 37)
# params after compiled.layout's 9: Rayleigh alpha [1/s], beta [s]
_RA, _RB = 9, 10
# the messenger's largest explicit sub-step [s] (0.9 of its stable step): a piece longer is sub-cycled
_HSUB = 11
