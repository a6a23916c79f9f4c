"""Plain-data summaries of a catenary's statics and modes, for tables and ``--json``.

The keys here are part of the CLI's ``--json`` interface (documented in the README); change
them only with care.
"""

from __future__ import annotations

import numpy as np

from .fem.model import Catenary
from .fem.modes import ModeSet


def statics_summary(cat: Catenary) -> dict:
    """Dropper lengths and tensions, heights at droppers and supports, messenger sag, residual.

    Heights are in metres, z up from the contact wire's design height at the supports.
    """
    geom, mesh, s = cat.geometry, cat.mesh, cat.static
    H = geom.system_height
    u = s.u
    m_d = u[mesh.dof("messenger", mesh.dropper_nodes)]
    c_d = u[mesh.dof("contact_wire", mesh.dropper_nodes)]
    m_s = u[mesh.dof("messenger", mesh.support_nodes)]
    c_s = u[mesh.dof("contact_wire", mesh.support_nodes)]
    m_all = u[mesh.dof("messenger", np.arange(mesh.n_nodes))]
    droppers = [
        {
            "index": i,
            "span": int(geom.dropper_span[i]),
            "x_m": float(geom.dropper_x[i]),
            "unstretched_length_m": float(s.dropper_unstretched_length[i]),
            "length_m": float(s.dropper_length[i]),
            "tension_n": float(s.dropper_tension[i]),
            "contact_wire_z_m": float(c_d[i]),
            "design_z_m": float(geom.dropper_design_z[i]),
            "messenger_z_m": float(H + m_d[i]),
        }
        for i in range(len(geom.dropper_x))
    ]
    supports = [
        {
            "index": j,
            "x_m": float(geom.support_x[j]),
            "contact_wire_z_m": float(c_s[j]),
            "messenger_z_m": float(H + m_s[j]),
            "support_force_n": float(s.support_force[j]),
            "steady_arm_force_n": float(s.steady_arm_force[j]),
        }
        for j in range(len(geom.support_x))
    ]
    sag = []
    for j in range(geom.n_spans):
        a, b = geom.support_x[j], geom.support_x[j + 1]
        inside = (mesh.x >= a) & (mesh.x <= b)
        low = int(np.argmin(m_all[inside]))
        ref = 0.5 * (m_s[j] + m_s[j + 1])
        sag.append(
            {
                "span": j,
                "messenger_sag_m": float(ref - m_all[inside][low]),
                "x_lowest_m": float(mesh.x[inside][low]),
            }
        )
    return {
        "model": {
            "n_spans": geom.n_spans,
            "length_m": float(geom.length),
            "n_nodes": mesh.n_nodes,
            "n_dof": mesh.n_dof,
            "n_free_dof": int(len(cat.free)),
            "n_droppers": int(len(geom.dropper_x)),
        },
        "droppers": droppers,
        "supports": supports,
        "messenger_sag": sag,
        "max_height_error_m": float(s.max_height_error),
        "residual": float(s.residual),
        "iterations": int(s.iterations),
        "total_dropper_tension_n": float(np.sum(s.dropper_tension)),
    }


def modes_summary(cat: Catenary, modes: ModeSet) -> dict:
    """Natural frequencies [Hz] and the size of the problem."""
    return {
        "frequencies_hz": [float(f) for f in modes.frequencies_hz],
        "n_modes": int(modes.n_modes),
        "n_dof": int(cat.n_dof),
        "n_free_dof": int(len(cat.free)),
    }
