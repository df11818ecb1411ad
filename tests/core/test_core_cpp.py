"""The C++ unit tests of the LAMMPS-free core (tests/core/cpp, one source per concept): every test
of the installed ``pfsph_core_tests`` binary is one pytest item.  And the core stays free of
LAMMPS and MPI: no header of either is included under src/core, and the test binary links
neither."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

import pfsph

ROOT = Path(__file__).resolve().parents[2]
CORE = ROOT / "src" / "core"
SOURCES = ROOT / "tests" / "core" / "cpp"
BINARY = pfsph.core_tests_path()


def _names() -> list[str]:
    out = subprocess.run([str(BINARY), "--list"], capture_output=True, text=True, timeout=60, check=True)
    return out.stdout.split()


NAMES = _names()


@pytest.mark.parametrize("name", NAMES)
def test_core(name):
    res = subprocess.run([str(BINARY), name], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-2000:]
    assert re.search(rf"^{re.escape(name)}\s+ok$", res.stdout, re.M), res.stdout


def test_every_source_test_is_in_the_binary():
    """The installed binary was built from these sources: the same test names."""
    declared = set()
    for src in sorted(SOURCES.glob("test_*.cpp")):
        found = re.findall(r"^TEST\((\w+)\)", src.read_text(), re.M)
        assert found, f"{src.name} declares no TEST"
        declared |= set(found)
    assert declared == set(NAMES)


def _lammps_headers() -> set[str]:
    import lammps

    inc = Path(lammps.__file__).resolve().parent / "include" / "lammps"
    return {p.name for p in inc.glob("*.h")}


def test_core_includes_no_lammps_or_mpi_header():
    """src/core includes its own headers, Eigen, the C++ standard library and omp.h only."""
    forbidden = _lammps_headers() | {"mpi.h"}
    assert "pointers.h" in forbidden and "atom.h" in forbidden
    own = {p.name for p in CORE.iterdir()}
    bad = []
    for src in sorted(CORE.iterdir()):
        text = src.read_text()
        for inc in re.findall(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]', text, re.M):
            allowed = inc in own or inc.startswith("Eigen/") or "." not in inc or inc == "omp.h"
            if inc in forbidden or not allowed:
                bad.append(f"{src.name}: #include {inc}")
        if re.search(r"\bMPI_\w+|\bLAMMPS_NS\b", text):
            bad.append(f"{src.name}: names MPI_ or LAMMPS_NS")
    assert not bad, bad


def test_core_binary_links_neither_lammps_nor_mpi():
    out = subprocess.run(["readelf", "-d", str(BINARY)], capture_output=True, text=True, check=True).stdout
    needed = re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", out)
    assert needed, out
    assert not [n for n in needed if "mpi" in n or "lammps" in n], needed
