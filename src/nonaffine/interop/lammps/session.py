"""One in-process LAMMPS instance set up for a fibre network.

The session reads a data file with the shared include files of ``potentials/`` (the same ones
the decks use), then evaluates forces at given positions, minimises, writes data files or runs
``dynamical_matrix``. Positions and forces cross the boundary as (N, 2) arrays in ascending
atom-ID order, which is the node order of :class:`nonaffine.model.network.Network`.

Under ``mpiexec -n P python ...`` every rank runs the same Python code; LAMMPS's gather and
scatter calls are collective and hand every rank the full arrays, so every rank computes the
same results and only rank 0 should write files (:attr:`LammpsSession.rank`).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import DataFileError, LammpsError
from ..io.lammps_coeffs import Coefficients
from .coeff_include import write_coefficient_include
from .library import clean_lammps_message, new_lammps
from .paths import SafeDir, is_verbatim, potentials_dir

#: Bond and angle styles that the shared settings can run (docs/conventions.md, LAMMPS mapping).
ANGLE_STYLES = ("cosine", "harmonic")
ATOM_STYLES = ("bond", "angle", "molecular", "full")
MIN_STYLES = ("cg", "sd", "hftn", "quickmin", "fire")
LINE_SEARCHES = ("backtrack", "quadratic", "forcezero")
#: LAMMPS stopping criteria of a converged ``minimize`` (every other one is a failure)
CONVERGED_STOPS = ("energy tolerance", "force tolerance", "forces are zero")
_STOP = "Stopping criterion ="


class LammpsRunError(LammpsError):
    """A LAMMPS command failed; the message is LAMMPS's own, on one line."""


@dataclass(frozen=True)
class MinimizeResult:
    """Outcome of a LAMMPS minimisation.

    Attributes
    ----------
    energy : float
        Final total potential energy (data-file energy units; not normalised by N).
    fnorm, fmax : float
        Final 2-norm of the force vector and largest force component (energy / length).
    iterations : int
        Minimiser iterations taken.
    r_nc : (N, 2) float
        Final positions in ascending atom-ID order (wrapped into the periodic box in x).
    stop : str
        LAMMPS's "Stopping criterion" ("energy tolerance", "force tolerance", "max
        iterations", "linesearch alpha is zero", ...; read from the log of the ``minimize``),
        "" when it could not be read (a session whose own log name is not plain).
    """

    energy: float
    fnorm: float
    fmax: float
    iterations: int
    r_nc: np.ndarray
    stop: str = ""

    @property
    def converged(self) -> bool:
        """Whether ``minimize`` stopped on its energy or force tolerance (or zero forces)."""
        return self.stop in CONVERGED_STOPS


def data_file_styles(path) -> dict:
    """The atom, bond and angle styles named in a data file's section comments.

    ``Atoms # angle``, ``Bond Coeffs # harmonic``, ``Angle Coeffs # cosine`` (as written by
    LAMMPS's ``write_data`` and by :func:`nonaffine.interop.io.lammps_data.write_lammps_data`). A file
    without the comments is taken to use ``atom_style angle`` and ``angle_style cosine``.
    """
    path = Path(path)
    styles = {"atom_style": "angle", "angle_style": "cosine"}
    try:
        fh = open(path, encoding="utf-8", errors="replace")
    except OSError as exc:
        raise DataFileError(path, None, f"cannot read the data file: {exc.strerror}") from None
    with fh:
        for lineno, line in enumerate(fh, start=1):
            if not line[:1].isalpha() or "#" not in line:
                continue
            head, _, style = line.partition("#")
            head, style = head.strip(), style.strip().split()
            style = style[0] if style else ""
            if head == "Atoms" and style:
                if style not in ATOM_STYLES:
                    raise DataFileError(
                        path, lineno, f"atom style '{style}' is not supported (use one of {', '.join(ATOM_STYLES)})"
                    )
                styles["atom_style"] = style
            elif head == "Bond Coeffs" and style and style != "harmonic":
                raise DataFileError(
                    path, lineno, f"bond style '{style}' is not supported (fibre networks use bond_style harmonic)"
                )
            elif head == "Angle Coeffs" and style:
                if style not in ANGLE_STYLES:
                    raise DataFileError(
                        path,
                        lineno,
                        f"angle style '{style}' is not supported (use cosine; harmonic is read for old files)",
                    )
                styles["angle_style"] = style
    return styles


def cutoff_for(net) -> float:
    """Pair and communication cutoff for ``net``: 3x its longest bond (NOTES-interop.md)."""
    if net.n_bonds == 0:
        return 1.0
    return 3.0 * float(net.bond_lengths().max())


def _finalize_mpi_at_exit(lmp) -> None:
    """Under mpiexec, call MPI_Finalize when Python exits (once; NOTES-interop.md)."""
    import atexit

    if getattr(_finalize_mpi_at_exit, "done", False):
        return
    lib = lmp.lib

    def finalize():
        import sys

        for stream in (sys.stdout, sys.stderr):  # mpiexec may drop output after MPI_Finalize
            with contextlib.suppress(Exception):
                stream.flush()
        with contextlib.suppress(Exception):
            lib.lammps_kokkos_finalize()
            lib.lammps_mpi_finalize()

    atexit.register(finalize)
    _finalize_mpi_at_exit.done = True


class LammpsSession:
    """A LAMMPS instance holding one network, read from a data file.

    Parameters
    ----------
    data : path
        LAMMPS data file (with its own Coeffs sections, or with ``coeffs``).
    cut : float, optional
        Pair and communication cutoff (length units); default: 3x the longest bond, measured by
        LAMMPS (``potentials/fibre_cutoff.lmp``).
    coeffs : Coefficients or path, optional
        Coefficients for after ``read_data``: a potentials file is read (and checked) by
        ``read_coefficients``, and LAMMPS includes only the ``bond_coeff`` / ``angle_coeff``
        lines written from the numbers read (:mod:`.coeff_include`), never the file itself.
    styles : dict, optional
        ``atom_style``, ``angle_style``, ``units``; default from :func:`data_file_styles`.
    log : path, optional
        LAMMPS log file (default: none).
    periodic : bool
        Read the box periodic in every direction (``boundary p p p``: fully periodic networks,
        triclinic data files with an ``xy xz yz`` line); default ``boundary p s p`` (x and z
        periodic, y shrink-wrapped, potentials/fibre_styles.lmp).

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(
        self,
        data,
        *,
        cut: float | None = None,
        coeffs=None,
        styles: dict | None = None,
        log=None,
        dimension: int = 2,
        periodic: bool = False,
    ):
        self.data = Path(data)
        self._log = None if log is None else Path(log)
        self.dim = int(dimension)  # LAMMPS ``dimension``; positions and forces are (N, dim)
        if not self.data.is_file():
            raise DataFileError(self.data, None, "no such data file")
        st = data_file_styles(self.data) if styles is None else dict(styles)
        self.lmp = None
        # every file name LAMMPS sees is verbatim (no blank, quote, '#', '$'): odd names are
        # linked into a private folder (paths.SafeDir), never parsed as LAMMPS syntax
        self._safe = SafeDir()
        try:
            variables = {
                "pot": str(self._safe.input(potentials_dir(), "potentials")),
                **{k: str(v) for k, v in st.items()},
            }
            bad = [f"{k} = {v!r}" for k, v in variables.items() if not is_verbatim(v)]
            if bad:
                raise LammpsError(f"LAMMPS settings must be plain words: {', '.join(bad)}")
            if self.dim != 2:
                variables["dim"] = str(self.dim)
            if cut is not None:
                variables["cut"] = repr(float(cut))
            if coeffs is not None:  # never the user's file: the lines nonaffine writes from it
                dest = self._safe.output("coeffs.lmp")
                write_coefficient_include(coeffs, dest, angle_style=st.get("angle_style", "cosine"))
                variables["coeffs"] = str(dest)
            args = ["-nocite", "-screen", "none", "-log", "none" if log is None else str(log)]
            for k, v in variables.items():
                args += ["-var", k, v]
            self.lmp = new_lammps(args)
            self.n_force_calls = 0
            pot = variables["pot"]
            self.command(f"include {pot}/fibre_styles.lmp")
            if periodic:
                self.command("boundary p p p")
            self.command(f"read_data {self._safe.input(self.data, 'input.data')}")
            self.command(f"include {pot}/fibre_settings.lmp")
            self.command("run 0 post no")
            self._init_ids()
            if self.nprocs > 1:
                _finalize_mpi_at_exit(self.lmp)
        except BaseException:
            self.close()
            raise

    # ---------------------------------------------------------------------------------------
    def command(self, cmd: str) -> None:
        """Run one LAMMPS command; a LAMMPS error becomes :class:`LammpsRunError`."""
        try:
            self.lmp.command(cmd)
        except Exception as exc:  # the LAMMPS module raises plain Exception
            raise LammpsRunError(f"LAMMPS: {clean_lammps_message(str(exc))}") from None

    def _init_ids(self):
        n = int(self.lmp.get_natoms())
        self.n_atoms = n
        tag_size = ctypes.sizeof(self.lmp.c_tagint)
        id_dtype = np.int64 if tag_size == 8 else np.int32
        # every rank needs all IDs (collective gather; atoms in any order, IDs not consecutive)
        ids = np.ctypeslib.as_array(self.lmp.gather_concat("id", 0, 1)).astype(np.int64)
        if ids.size != n:  # pragma: no cover - defensive
            raise LammpsRunError(f"LAMMPS returned {ids.size} atom IDs for {n} atoms")
        self.atom_id_n = np.sort(ids)
        self._ids_c = np.ascontiguousarray(self.atom_id_n, dtype=id_dtype)
        self._ids_ptr = self._ids_c.ctypes.data_as(ctypes.POINTER(self.lmp.c_tagint))
        self._x_buf = np.zeros((n, 3))

    @property
    def nlocal(self) -> int:
        return int(self.lmp.extract_global("nlocal"))

    @property
    def rank(self) -> int:
        return int(self.lmp.extract_setting("world_rank"))

    @property
    def nprocs(self) -> int:
        return int(self.lmp.extract_setting("world_size"))

    # ---------------------------------------------------------------------------------------
    def positions(self) -> np.ndarray:
        """Current positions, (N, 2), ascending atom ID."""
        x = self.lmp.gather_atoms_subset("x", 1, 3, self.n_atoms, self._ids_ptr)
        return np.ctypeslib.as_array(x).reshape(self.n_atoms, 3)[:, : self.dim].copy()

    def set_positions(self, r_nc: np.ndarray) -> None:
        r = np.asarray(r_nc, dtype=float)
        if r.shape != (self.n_atoms, self.dim):
            raise ValueError(f"positions must have shape ({self.n_atoms}, {self.dim}), got {r.shape}")
        self._x_buf[:, : self.dim] = r
        if self.dim == 2:
            self._x_buf[:, 2] = 0.0
        ptr = self._x_buf.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        try:
            self.lmp.scatter_atoms_subset("x", 1, 3, self.n_atoms, self._ids_ptr, ptr)
        except Exception as exc:
            raise LammpsRunError(f"LAMMPS: {clean_lammps_message(str(exc))}") from None

    def forces(self, r_nc: np.ndarray | None = None) -> np.ndarray:
        """Forces (N, 2) at positions ``r_nc`` (default: the current ones), ascending atom ID.

        Each call is a ``run 0``: LAMMPS re-builds ghosts and neighbour lists, so any positions
        (wrapped or not) are handled, on any number of ranks.
        """
        if r_nc is not None:
            self.set_positions(r_nc)
        self.command("run 0 post no")
        self.n_force_calls += 1
        try:
            f = self.lmp.gather_atoms_subset("f", 1, 3, self.n_atoms, self._ids_ptr)
        except Exception as exc:
            raise LammpsRunError(f"LAMMPS: {clean_lammps_message(str(exc))}") from None
        return np.ctypeslib.as_array(f).reshape(self.n_atoms, 3)[:, : self.dim].copy()

    def energy(self) -> float:
        """Total potential energy at the last run (not normalised by N)."""
        return float(self.lmp.get_thermo("pe"))

    def minimize(
        self,
        *,
        etol: float = 0.0,
        ftol: float = 1e-10,
        maxiter: int = 100000,
        maxeval: int = 1000000,
        min_style: str = "cg",
        line: str | None = None,
    ) -> MinimizeResult:
        """Minimise the energy with LAMMPS's ``minimize`` (no clamped nodes, no boundary force).

        The ``minimize`` is logged to a private file (then the session's own log, if any, is
        reopened in append mode) to read its stopping criterion; the velocities are zeroed
        afterwards (``fire`` and ``quickmin`` leave them non-zero, and they would enter the
        pressure). ``line``: ``min_modify line`` (LAMMPS's default: backtrack)."""
        if min_style not in MIN_STYLES:  # a word that becomes part of a LAMMPS command
            raise LammpsError(f"min_style must be one of {', '.join(MIN_STYLES)}, got {min_style!r}")
        if line is not None and line not in LINE_SEARCHES:
            raise LammpsError(f"line must be one of {', '.join(LINE_SEARCHES)}, got {line!r}")
        step0 = int(self.lmp.extract_global("ntimestep"))
        self.command(f"min_style {min_style}")
        if line is not None:  # after min_style, which resets the min_modify settings
            self.command(f"min_modify line {line}")
        stop_log = None
        if self._log is None or is_verbatim(self._log.absolute()):
            stop_log = self._safe.output("minimize.log")
            self.command(f"log {stop_log}")
        try:
            self.command(f"minimize {etol!r} {ftol!r} {int(maxiter)} {int(maxeval)}")
        finally:
            if stop_log is not None:  # closes the private log (rank 0 writes it)
                self.command("log none" if self._log is None else f"log {self._log.absolute()} append")
        iters = int(self.lmp.extract_global("ntimestep")) - step0
        self.command("velocity all set 0.0 0.0 0.0")
        self.command("run 0 post no")  # collective: rank 0 has closed the log when it returns
        return MinimizeResult(
            energy=self.energy(),
            fnorm=float(self.lmp.get_thermo("fnorm")),
            fmax=float(self.lmp.get_thermo("fmax")),
            iterations=iters,
            r_nc=self.positions(),
            stop=_stopping_criterion(stop_log),
        )

    def _written(self, path, name: str):
        """Where LAMMPS writes ``path``: beside it if its name is verbatim, else in the safe
        folder; then :meth:`_deliver` moves it into place as a whole file (rank 0)."""
        path = Path(path).absolute()
        if is_verbatim(path):
            return path.parent / f".{path.name}.lammps.tmp"
        return self._safe.output(name)

    def _deliver(self, written: Path, path) -> None:
        try:
            if self.rank == 0:
                if written.parent == self._safe.path:
                    SafeDir.deliver(written, path)
                else:
                    os.replace(written, path)
        finally:
            if self.rank == 0:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(written)

    def write_data(self, path) -> None:
        """``write_data`` to ``path`` as a whole file (any file name; see :class:`SafeDir`)."""
        tmp = self._written(path, "written.data")
        try:
            self.command(f"write_data {tmp}")
        except BaseException:
            self._deliver_failed(tmp)
            raise
        self._deliver(tmp, path)

    def _deliver_failed(self, tmp: Path) -> None:
        if self.rank == 0:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)

    def dynamical_matrix(self, path, *, delta: float = 1e-5, binary: str = "yes") -> None:
        """Run ``dynamical_matrix all regular delta`` and write it to ``path``.

        LAMMPS indexes the matrix as if the atom IDs were 1..N (:mod:`.renumber`): refused
        for other IDs (:func:`network_session` renumbers them on the way in).
        """
        if not np.array_equal(self.atom_id_n, np.arange(1, self.n_atoms + 1)):
            raise LammpsError(
                "LAMMPS dynamical_matrix needs atom IDs 1..N (it indexes rows "
                "by ID); read the network through network_session, which "
                "renumbers them"
            )
        if binary not in ("yes", "no", "gzip"):
            raise ValueError(f"binary must be yes, no or gzip, not {binary!r}")
        path = Path(path).absolute()
        tmp = path if is_verbatim(path) else self._safe.output("dynmat.bin")
        gz = ".gz" if binary == "gzip" else ""
        try:
            self.command(f"dynamical_matrix all regular {float(delta)!r} file {tmp} binary {binary}")
        except BaseException:
            self._deliver_failed(Path(str(tmp) + gz))
            raise
        if tmp != path:
            self._deliver(Path(str(tmp) + gz), Path(str(path) + gz))

    # ---------------------------------------------------------------------------------------
    def close(self) -> None:
        lmp = getattr(self, "lmp", None)
        if lmp is not None:
            with contextlib.suppress(Exception):
                lmp.close()
            self.lmp = None
        safe = getattr(self, "_safe", None)
        if safe is not None:
            safe.close()
            self._safe = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def _stopping_criterion(log) -> str:
    """The last "Stopping criterion = ..." of a LAMMPS log ("" if none or no log)."""
    if log is None:
        return ""
    try:
        lines = Path(log).read_text(errors="replace").splitlines()
    except OSError:
        return ""
    found = [ln.split(_STOP, 1)[1].strip() for ln in lines if _STOP in ln]
    return found[-1] if found else ""


def box_holding_nodes(net):
    """``net`` with its y bounds widened to hold every node.

    ``read_data`` loses atoms outside the box in the shrink-wrapped y direction ("Did not
    assign all atoms correctly"); a network whose positions were changed (jittered, relaxed)
    may keep the bounds of the old positions.
    """
    from dataclasses import replace

    lo, hi = np.array(net.box_lo, float), np.array(net.box_hi, float)
    y = net.r_nc[:, 1]
    pad = 1e-6 * max(1.0, float(np.ptp(y)))
    if y.min() >= lo[1] and y.max() <= hi[1]:
        return net
    lo[1] = min(lo[1], y.min() - pad)
    hi[1] = max(hi[1], y.max() + pad)
    return replace(net, box_lo=lo, box_hi=hi)


@contextlib.contextmanager
def network_session(net, *, data=None, coeffs=None, log=None):
    """A :class:`LammpsSession` for ``net``: LAMMPS reads ``data`` if given (the file ``net``
    was read from, so that LAMMPS sees its own coefficients), else a data file written from
    ``net`` into a temporary folder.

    LAMMPS always sees atom IDs 1..N, in ``net``'s node order (ascending atom ID): a file with
    gaps or another numbering is renumbered on the way in (:mod:`.renumber`; ``dynamical_matrix``
    needs it, and ``atom_modify map`` then stays N long). The session's IDs are therefore
    1..N, and its arrays (node order) map to ``net``'s nodes one to one. A fully periodic ``net``
    is read ``boundary p p p`` (its data file is a triclinic cell)."""
    from dataclasses import replace

    from ..io.lammps_data import write_lammps_data
    from .renumber import ids_are_consecutive, renumber_data_file

    with tempfile.TemporaryDirectory(prefix="nonaffine-lmp-") as tmp:
        n = net.n_nodes
        if data is None:
            data = Path(tmp) / "network.data"
            write_lammps_data(replace(box_holding_nodes(net), atom_id_n=np.arange(1, n + 1)), data)
            if net.n_triplets == 0 and coeffs is None:
                # the writer declares one angle (bond) type even when there are none, and
                # LAMMPS refuses to run with a type whose coefficients are not set
                coeffs = Coefficients(angle_default=(0.0,), bond_default=None if net.n_bonds else (0.0, 1.0))
        elif not ids_are_consecutive(net.atom_id_n):
            data = renumber_data_file(data, Path(tmp) / "renumbered.data", net.atom_id_n)
        with LammpsSession(
            data, cut=cutoff_for(net), coeffs=coeffs, log=log, dimension=net.dimension, periodic=net.fully_periodic
        ) as s:
            if s.n_atoms != n or not ids_are_consecutive(s.atom_id_n):
                raise LammpsError(
                    f"LAMMPS read {s.n_atoms} atoms from {data}, but the network has {n} nodes (or other atom IDs)"
                )
            yield s
