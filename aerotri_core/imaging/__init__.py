"""Image-coordinate models: interior orientation, lens distortion, refraction, earth curvature."""
