"""pfsph: the stabilised Total Lagrangian p-F JST-CSPH method as a LAMMPS plugin.

Importing this package makes ``from lammps import lammps`` work in a plain Python process:
it preloads the ``mpich`` wheel's ``libmpi.so.12`` (the ``lmp`` launcher sets
``LD_LIBRARY_PATH`` for that, an interpreter cannot).  The styles themselves are loaded by
LAMMPS through the ``lammps.plugins`` entry point, which points at :func:`plugin_dir`.
"""

from __future__ import annotations

import ctypes
import os
from importlib import metadata
from pathlib import Path

__all__ = ["plugin_dir", "plugin_path", "core_path", "core_tests_path", "STYLES", "preload_mpi"]
__version__ = "0.1.0"

PLUGIN_NAME = "pfsphplugin.so"
CORE_NAME = "pfsphcore.so"
CORE_TESTS_NAME = "pfsph_core_tests"

#: every style the plugin registers, as (category, name) in the form ``lammps.has_style`` takes
STYLES = (
    ("pair", "pfsph"),
    ("pair", "pfsph/omp"),
    ("fix", "pfsph/integrate"),
    ("fix", "pfsph/velocity"),
    ("fix", "pfsph/symmetry"),
    ("fix", "pfsph/traction"),
    ("fix", "pfsph/contact"),
    ("fix", "PFSPH_STATE"),
    ("compute", "pfsph/global"),
    ("compute", "pfsph/atom"),
    ("command", "pfsph/set"),
)


def _installed_file(name: str) -> Path | None:
    """The installed copy of ``name``: beside this file, else from the distribution's record
    (an editable install keeps compiled files apart from the Python sources)."""
    here = Path(__file__).resolve().parent / name
    if here.exists():
        return here
    try:
        files = metadata.files("pfsph") or []
    except metadata.PackageNotFoundError:
        return None
    for f in files:
        if f.name == name:
            p = Path(f.locate()).resolve()
            if p.exists():
                return p
    return None


def plugin_path() -> Path:
    """Full path of ``pfsphplugin.so``; raises FileNotFoundError when the package is not built."""
    return _required(PLUGIN_NAME)


def _required(name: str) -> Path:
    p = _installed_file(name)
    if p is None:
        raise FileNotFoundError(f"pfsph: {name} is not installed; run 'pip install .'")
    return p


def core_path() -> Path:
    """Full path of the LAMMPS-free numerics library used by the unit tests (ctypes)."""
    return _required(CORE_NAME)


def core_tests_path() -> Path:
    """Full path of the C++ unit-test binary of the core (tests/core/cpp)."""
    return _required(CORE_TESTS_NAME)


def plugin_dir() -> str:
    """Entry point of the ``lammps.plugins`` group: the folder that holds ``pfsphplugin.so``."""
    try:
        return str(plugin_path().parent)
    except FileNotFoundError:
        return str(Path(__file__).resolve().parent)


def preload_mpi() -> None:
    """Load the mpich wheel's ``libmpi.so.12`` with RTLD_GLOBAL so that LAMMPS's shared
    library resolves it without ``LD_LIBRARY_PATH``.  Harmless when already loaded."""
    try:
        libs = [p for p in (metadata.files("mpich") or []) if p.name == "libmpi.so.12"]
    except metadata.PackageNotFoundError:
        return
    for p in libs:
        path = Path(p.locate())
        if path.exists():
            ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL)
            # the lmp launcher and subprocesses started from here find it too
            ld = os.environ.get("LD_LIBRARY_PATH", "")
            if str(path.parent) not in ld.split(":"):
                os.environ["LD_LIBRARY_PATH"] = f"{ld}:{path.parent}" if ld else str(path.parent)
            return


preload_mpi()
