"""Geometry that never changes during optimisation: UVs, cameras, ray-cast G-buffers, cleaning."""
