"""Running LAMMPS for fibre networks: the wheel's library in-process, or ``lmp`` / ``mpiexec``.

- :mod:`.library` loads the ``lammps[mpi]`` wheel (its ``libmpi.so.12`` first, RTLD_GLOBAL);
- :mod:`.session` drives one in-process LAMMPS instance with the shared ``potentials/`` settings:
  forces at given positions, minimisation, ``write_data``, ``dynamical_matrix``;
- :mod:`.deck` runs the decks in ``inputs/`` with ``lmp`` or ``mpiexec -n P lmp``;
- :mod:`.dynmat` the ``lammps`` Hessian route (LAMMPS ``dynamical_matrix``);
- :mod:`.colored` the ``lammps-colored`` route (a coloured finite-difference sparse Hessian);

Every LAMMPS failure is raised as :class:`nonaffine.errors.LammpsError` (or a subclass) whose
one-line message carries LAMMPS's own error text. The ``relax``, ``hessian``, ``crossval`` and
``renumber`` commands are in :mod:`nonaffine.cli.lammps`.
"""

from .library import lammps_available
from .session import LammpsSession, MinimizeResult

__all__ = ["LammpsSession", "MinimizeResult", "lammps_available"]
