"""The installed pantodyn version, in one place (results files and caches record it).

Imported by the package's ``__init__`` and by the modules that write files, without importing
the package's public API (which would make a circle through ``pantodyn/__init__.py``).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("pantodyn")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"
