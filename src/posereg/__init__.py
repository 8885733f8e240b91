"""posereg: a reproducible DVC pipeline for single-image 6-DoF pose regression."""

__version__ = "0.1.0"
