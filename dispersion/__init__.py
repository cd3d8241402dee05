"""dispersion: where a rocket and its parts can come down, and how sure we can be."""

__version__ = "0.1.0"
