"""The one alias for numpy arrays in type hints, ``Array``, imported by every module that needs it.

Shapes and dtypes go in the docstrings (``p : ndarray, shape (N, D)``): arrays are float64
unless a docstring says otherwise (index arrays are integers, masks booleans).
"""

from __future__ import annotations

from typing import Any

from numpy.typing import NDArray

__all__ = ["Array"]

Array = NDArray[Any]
