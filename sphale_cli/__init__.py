"""sphale: SPH-ALE-MOOD for weakly compressible viscous flow."""
__version__ = "0.1.0"
