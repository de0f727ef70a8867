"""Where the shared LAMMPS include files (``potentials/``) and decks (``inputs/``) live.

They sit at the top of the source tree, beside ``src/``; an installed (non-editable) package
carries copies in ``nonaffine/share/`` (links in the source tree). ``NONAFFINE_LAMMPS_DIR`` (a
folder holding ``potentials/`` and ``inputs/``) overrides both.
"""

from __future__ import annotations

import os
from pathlib import Path

from ...errors import LammpsError


def _root() -> Path:
    env = os.environ.get("NONAFFINE_LAMMPS_DIR")
    if env:
        return Path(env).resolve()
    tree = Path(__file__).resolve().parents[4]
    if (tree / "potentials" / "fibre_styles.lmp").is_file():
        return tree
    return Path(__file__).resolve().parents[2] / "share"


def potentials_dir() -> Path:
    """The folder of ``fibre_styles.lmp``, ``fibre_settings.lmp`` and ``fibre_cutoff.lmp``."""
    d = _root() / "potentials"
    if not (d / "fibre_styles.lmp").is_file():
        raise LammpsError(
            f"the LAMMPS include files were not found in {d}; set NONAFFINE_LAMMPS_DIR to the "
            "folder that holds potentials/ and inputs/"
        )
    return d


def deck_path(name: str) -> Path:
    """The deck ``inputs/<name>``."""
    p = _root() / "inputs" / name
    if not p.is_file():
        raise LammpsError(f"the LAMMPS deck {p} was not found; set NONAFFINE_LAMMPS_DIR")
    return p


# ------------------------------------------------------------------------------- safe names
#: Characters LAMMPS reads verbatim in a command or a substituted variable: no blank (word
#: split), no quote, no ``#`` (comment), no ``$`` or ``&`` (variables, continuation).
_VERBATIM = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_./+-=,@%~:")


def is_verbatim(path) -> bool:
    """True if ``str(path)`` reaches LAMMPS unchanged as one word in any command or variable."""
    s = str(path)
    return bool(s) and set(s) <= _VERBATIM


class SafeDir:
    """A private temporary folder whose absolute name LAMMPS reads verbatim.

    Every file name LAMMPS sees goes through it: an input whose name is not verbatim
    (:func:`is_verbatim`: blanks, quotes, ``#``, ``$``...) is linked in under a plain name
    (:meth:`input`), and outputs are written here and moved to their place afterwards
    (:meth:`output`, :meth:`deliver`). So no user file name is ever parsed as LAMMPS syntax.
    """

    def __init__(self, prefix: str = "nonaffine-lmp-"):
        import tempfile

        candidates = [None, "/tmp", "/var/tmp", "/dev/shm"]
        for base in candidates:
            if base is not None and not os.path.isdir(base):
                continue
            d = Path(tempfile.mkdtemp(prefix=prefix, dir=base)).resolve()
            if is_verbatim(d):
                self.path = d
                return
            os.rmdir(d)
        raise LammpsError(
            "no temporary folder has a name LAMMPS can read verbatim (blanks, quotes, '#' or "
            "'$' in it): set TMPDIR to a plain folder such as /tmp"
        )

    def input(self, path, name: str) -> Path:
        """``path`` itself if its absolute name is verbatim, else a link ``name`` to it here."""
        p = Path(path).absolute()
        if is_verbatim(p):
            return p
        link = self.path / name
        if p.suffix == ".gz":  # read_data decompresses by suffix
            link = link.with_name(link.name + ".gz")
        link.symlink_to(p.resolve())
        return link

    def output(self, name: str) -> Path:
        """A path here for LAMMPS to write (move it with :meth:`deliver`)."""
        return self.path / name

    @staticmethod
    def deliver(written, dest) -> None:
        """Move the file LAMMPS wrote to ``dest``: whole, through a temporary file beside it."""
        import shutil

        from ...util.atomic import atomic_path

        with atomic_path(Path(dest)) as tmp:
            shutil.copyfile(written, tmp)
        os.unlink(written)

    def close(self) -> None:
        import shutil

        shutil.rmtree(self.path, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
