"""afp-cosim: co-simulation of a cooperative robot cell for automated fiber placement."""

from __future__ import annotations

__version__ = "0.1.0"
