"""The version of frpqp, written once: pyproject.toml reads it; frpqp.__version__ and frpqp --version show it."""

__version__ = "0.2.0"
