"""pantodyn: pantograph-catenary dynamic interaction.

Public API::

    cfg = pantodyn.load_config("en50318-2002", overrides=["line.spans=5"])
    cat = pantodyn.build_catenary(cfg)        # FE model in its static state
    modes = pantodyn.compute_modes(cat, max_freq=40.0)
"""

from importlib.metadata import PackageNotFoundError, version

from .config import ConfigError, ModelConfig, load_config, preset_names
from .fem import Catenary, StaticsError, build_catenary

try:
    __version__ = version("pantodyn")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

__all__ = [
    "Catenary",
    "ConfigError",
    "ModelConfig",
    "StaticsError",
    "__version__",
    "build_catenary",
    "load_config",
    "preset_names",
]
