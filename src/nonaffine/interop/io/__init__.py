"""Readers and writers: LAMMPS data files, dynamical matrices, ASE and phonopy objects."""
