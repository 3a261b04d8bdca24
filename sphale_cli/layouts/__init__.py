"""Particle layouts: positions and volumes for a domain."""
from .cartesian import cartesian
from .delaunay import delaunay_barycentres, perturbed
from .domains import Disc, Rectangle
from .radial import radial

__all__ = ["Disc", "Rectangle", "cartesian", "delaunay_barycentres", "perturbed", "radial"]
