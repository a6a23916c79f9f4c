"""pantodyn: pantograph-catenary dynamic interaction.

Public API::

    cfg = pantodyn.load_config("en50318-2002", overrides=["line.spans=5"])
    cat = pantodyn.build_catenary(cfg)        # FE model in its static state
    modes = pantodyn.compute_modes(cat, max_freq=40.0)
    result = pantodyn.simulate(cfg, speed_kmh=300)   # -> Result (statistics, to_dataset())
"""

from .config import ConfigError, ModelConfig, load_config, preset_names
from .fem import Catenary, StaticsError, build_catenary
from .version import __version__


def __getattr__(name):
    # loaded on first use: they pull in xarray / the solvers, which plain CLI commands skip
    if name == "simulate":
        from .simulation import simulate

        return simulate
    if name == "compute_modes":
        from .fem.modes import compute_modes

        return compute_modes
    if name == "Result":
        from .results import Result

        return Result
    raise AttributeError(f"module 'pantodyn' has no attribute {name!r}")


__all__ = [
    "Catenary",
    "Result",
    "compute_modes",
    "simulate",
    "ConfigError",
    "ModelConfig",
    "StaticsError",
    "__version__",
    "build_catenary",
    "load_config",
    "preset_names",
]
