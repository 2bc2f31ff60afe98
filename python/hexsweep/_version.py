"""The package's version (as python/pyproject.toml and Cargo.toml give it)."""

__version__ = "0.1.0"
