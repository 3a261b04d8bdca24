"""Particle layouts: positions and volumes for a domain."""
from .cartesian import cartesian

__all__ = ["cartesian"]
