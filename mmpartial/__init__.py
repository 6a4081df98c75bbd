"""mmpartial: partial non-rigid shape matching with multiple Riemannian metrics."""
__version__ = "0.1.0"
