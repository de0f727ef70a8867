"""Network generators: the diluted triangular lattice, and the peptide self-assembly model."""

from .triangular import diluted_triangular

__all__ = ["diluted_triangular"]
