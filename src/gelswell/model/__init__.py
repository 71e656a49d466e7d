"""The physics, free of dolfinx: parameters and presets, the constitutive law (tensor form,
NumPy and UFL), the membrane laws, the exact equilibrium and the time scales
(docs/model.md)."""
