"""Model configuration: schema, loading, presets, writing."""

from .loader import ConfigError, config_from_dict, load_config, parse_overrides, preset_names
from .schema import ModelConfig
from .writer import leaf_keys, to_toml

__all__ = [
    "ConfigError",
    "ModelConfig",
    "config_from_dict",
    "leaf_keys",
    "load_config",
    "parse_overrides",
    "preset_names",
    "to_toml",
]
