"""Geometry shared by every stage: rotations, frames (CRS ↔ local Cartesian), geocentric
coordinates, the collinearity equations, CRS parsing."""
