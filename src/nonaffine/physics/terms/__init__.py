"""Energy terms. Each term module offers vectorised energy, gradient and Hessian blocks.

A term acts on groups of ``m`` nodes (``m = 2`` for a bond, ``3`` for a bending triplet) and
returns, for ``G`` groups:

- ``nodes(net) -> (G, m)`` int: the node indices of each group;
- ``energy(net, r_nc) -> (G,)`` float;
- ``gradient(net, r_nc) -> (G, m, d)``: dE/dr of each node of each group;
- ``hessian_blocks(net, r_nc) -> (G, d m, d m)``: second derivatives in the order
  (node 0 x, node 0 y, [node 0 z,] node 1 x, ...).

The dimension d is ``r_nc.shape[1]`` (2 or 3); the terms are written with vectors and need
nothing else to work in 3D.

Only :mod:`nonaffine.physics.hessian` assembles them into global arrays and sparse matrices.
"""

from . import bend, stretch

TERMS = (stretch, bend)

__all__ = ["TERMS", "bend", "stretch"]
