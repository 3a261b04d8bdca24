"""Initial conditions by name: each maps positions to (density, velocity, pressure or None)."""
