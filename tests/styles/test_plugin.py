"""The plugin loads: every style is registered, and the three entry paths (lmp -in deck,
mpirun -np 2 lmp -in deck, Python ``from lammps import lammps``) find the styles without a
``plugin load`` line.  A failed auto-load is only a log line ("Loaded 0 plugins"), so these
assertions are what catches a broken install."""

from __future__ import annotations

import re

import pytest

import pfsph
from conftest import DECKS, run_lmp
from pfsph.io import error_lines, read_thermo

DECK = DECKS / "foundation_plugin.lmp"
NSTEPS = 10
RESULT = re.compile(r"^PFSPH_RESULT (\S+) (\S+)$", re.M)


def test_styles_list_is_complete():
    names = {n for _, n in pfsph.STYLES}
    for required in (
        "pfsph",
        "pfsph/integrate",
        "pfsph/velocity",
        "pfsph/symmetry",
        "PFSPH_STATE",
        "pfsph/global",
        "pfsph/atom",
    ):
        assert required in names


@pytest.mark.parametrize("category,name", pfsph.STYLES, ids=[f"{c}:{n}" for c, n in pfsph.STYLES])
def test_style_registered(lmp, category, name):
    assert lmp.has_style(category, name), f"{category} style {name} is not registered"


def test_has_style_is_not_vacuous(lmp):
    """has_style really answers: an unknown name is reported missing."""
    assert lmp.has_style("pair", "lj/cut")
    assert not lmp.has_style("pair", "pfsph_no_such_style")
    assert not lmp.has_style("fix", "pfsph/no_such_style")


def test_plugin_file_is_installed():
    path = pfsph.plugin_path()
    assert path.is_file() and path.name == "pfsphplugin.so"


def _check_deck_output(out: str):
    assert "Unrecognized" not in out, out[-3000:]
    assert not error_lines(out), out[-3000:]
    m = re.search(r"Loaded (\d+) plugins from (\S+)", out)
    assert m and int(m.group(1)) >= 1, "the pfsph plugin was not auto-loaded:\n" + out[-3000:]
    th = read_thermo(out)
    assert th and th[-1]["Step"][-1] == NSTEPS
    res = RESULT.search(out)
    assert res, out[-3000:]
    etot, minj = float(res.group(1)), float(res.group(2))
    assert 0.9 < minj < 1.0  # the block was compressed (clamped base, moving top)
    return etot, minj


def test_entry_lmp(tmp_path):
    rc, out = run_lmp(DECK, np=1, cwd=tmp_path, timeout=60)
    assert rc == 0, out[-3000:]
    _check_deck_output(out)


@pytest.mark.mpi
def test_entry_mpirun_np2(tmp_path):
    rc, out = run_lmp(DECK, np=2, cwd=tmp_path, timeout=60)
    assert rc == 0, out[-3000:]
    assert (
        "2 by 1 by 1 MPI processor grid" in out
        or "1 by 2 by 1 MPI processor grid" in out
        or "1 by 1 by 2 MPI processor grid" in out
    )
    etot2, minj2 = _check_deck_output(out)
    rc1, out1 = run_lmp(DECK, np=1, cwd=tmp_path / "np1", timeout=60)
    etot1, minj1 = _check_deck_output(out1)
    # the totals are MPI sums (order depends on the rank count): equal to round-off
    assert etot2 == pytest.approx(etot1, rel=1e-12)
    assert minj2 == minj1


def test_entry_python(tmp_path):
    """``import pfsph; from lammps import lammps`` runs the same deck in-process."""
    from lammps import lammps

    log = tmp_path / "log.lammps"
    inst = lammps(cmdargs=["-log", str(log), "-screen", "none", "-nocite"])
    try:
        inst.file(str(DECK))
        etot = inst.extract_compute("e", 0, 1)  # LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR
        assert inst.get_thermo("step") == NSTEPS
        assert etot is not None
        e3 = etot[2]
    finally:
        inst.close()
    out = log.read_text()
    etot_log, _ = _check_deck_output(out)
    assert e3 == etot_log
    # and the same numbers as the lmp executable
    rc, out1 = run_lmp(DECK, np=1, cwd=tmp_path / "lmp", timeout=60)
    etot1, _ = _check_deck_output(out1)
    assert etot_log == etot1


def test_a_folder_twice_in_the_plugin_path_loads_the_plugin_once(tmp_path):
    """The lammps wheel's launcher puts pfsph's folder in front of the LAMMPS_PLUGIN_PATH it
    inherits, so a child of a process that imported lammps (which did the same) names the folder
    twice and LAMMPS loads the plugin twice.  The second load adds nothing: each of the plugin's
    messages comes once (here the warning about a bad PFSPH_SUM_VECTORS), the log says why, and
    the deck runs.  The launcher is run directly, not through pfsph.run (which avoids the double
    path)."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, LAMMPS_PLUGIN_PATH=pfsph.plugin_dir(), PFSPH_SUM_VECTORS="bogus")
    lmp = os.path.join(os.path.dirname(sys.executable), "lmp")
    proc = subprocess.run(
        [lmp, "-in", str(DECK), "-screen", "none", "-log", "log.lammps", "-nocite"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    out = (tmp_path / "log.lammps").read_text()
    assert proc.returncode == 0, out[-3000:] + proc.stderr[-2000:]
    assert out.count("Loaded 1 plugins from") == 2, "the folder was not named twice: the test would say nothing"
    assert out.count("PFSPH_SUM_VECTORS='bogus'") == 1, out[:3000]
    assert "this load adds nothing" in out
    _check_deck_output(out)
