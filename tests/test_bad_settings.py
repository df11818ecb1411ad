"""Bad input gives a clean ``ERROR:`` that names the offending command, keyword or value.

Each case edits a small deck that runs fine as is (checked by ``test_base_deck_runs``), runs it
out of process and asserts: non-zero exit status, a line starting with "ERROR", and that the
error names the keyword / value.  A few cases are repeated in-process to check that the Python
module raises an exception whose text starts with "ERROR:" and that the instance stays usable.
"""
from __future__ import annotations

import re

import pytest

from conftest import error_lines, read_thermo, run_lmp

BASE = """\
units           si
dimension       3
boundary        s s s
atom_modify     map array
lattice         sc 0.1
region          body block 0 0.4 0 0.4 0 0.4 units box
create_box      1 body
create_atoms    1 region body
mass            1 1.0
pair_style      pfsph hratio 1.3
pair_coeff      * * neohookean rho 1000 E 1e6 nu 0.3
neighbor        0.02 bin
region          base block INF 0.05 INF INF INF INF units box
group           base region base
velocity        all set 0 0 -1 units box
fix             clamp base pfsph/velocity 0 0 0
fix             step all pfsph/integrate
compute         e all pfsph/global
compute         s all pfsph/atom pressure J
thermo_style    custom step c_e[3] c_e[10]
run             5
"""


def edit(deck: str, old: str, new: str) -> str:
    """Replace the line starting with ``old`` (its first words) by ``new`` ('' deletes it)."""
    lines = deck.splitlines()
    hits = [k for k, ln in enumerate(lines) if ln.split() == old.split() or ln.startswith(old)]
    assert len(hits) == 1, f"edit: {old!r} matches {len(hits)} lines"
    if new:
        lines[hits[0]] = new
    else:
        del lines[hits[0]]
    return "\n".join(lines) + "\n"


def before_run(deck: str, line: str) -> str:
    return deck.replace("run             5\n", line + "\nrun             5\n")


# (id, deck, regular expressions that the ERROR line must match, case-insensitive)
CASES = [
    # atom bookkeeping
    ("no-atom-map", edit(BASE, "atom_modify", ""), [r"atom map", r"atom_modify map"]),
    ("atom-ids-off", edit(BASE, "atom_modify", "atom_modify     id no map array"), [r"atoms? .*IDs"]),
    ("atom-ids-off-no-map", edit(BASE, "atom_modify", "atom_modify     id no"), [r"atoms? .*IDs"]),
    # unknown keywords
    ("pair-style-keyword", edit(BASE, "pair_style", "pair_style      pfsph hratio 1.3 bogus 2"),
     [r"pair_style pfsph", r"unknown keyword bogus"]),
    ("pair-coeff-keyword", edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho 1000 E 1e6 nu 0.3 bogus 1"),
     [r"pair_coeff", r"bogus"]),
    ("pair-coeff-model", edit(BASE, "pair_coeff", "pair_coeff      * * rubber rho 1000 E 1e6 nu 0.3"),
     [r"pair_coeff", r"rubber"]),
    ("integrate-keyword", edit(BASE, "fix             step", "fix             step all pfsph/integrate bogus 1"),
     [r"pfsph/integrate", r"unknown keyword bogus"]),
    ("integrate-scheme", edit(BASE, "fix             step", "fix             step all pfsph/integrate scheme euler"),
     [r"scheme", r"euler"]),
    ("compute-atom-keyword", edit(BASE, "compute         s", "compute         s all pfsph/atom pressure bogus"),
     [r"pfsph/atom", r"unknown keyword bogus"]),
    ("compute-global-keyword", edit(BASE, "compute         e", "compute         e all pfsph/global bogus"),
     [r"pfsph/global", r"bogus"]),
    ("velocity-keyword", edit(BASE, "fix             clamp", "fix             clamp base pfsph/velocity 0 0 0 bogus"),
     [r"pfsph/velocity", r"bogus"]),
    # material values
    ("nu-0.5", edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho 1000 E 1e6 nu 0.5"), [r"\bnu\b", r"0\.5"]),
    ("nu-0.7", edit(BASE, "pair_coeff", "pair_coeff      * * linear rho 1000 E 1e6 nu 0.7"), [r"\bnu\b", r"0\.7"]),
    ("E-zero", edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho 1000 E 0 nu 0.3"), [r"\bE\b", r"> 0"]),
    ("E-negative", edit(BASE, "pair_coeff", "pair_coeff      * * linear rho 1000 E -1e6 nu 0.3"), [r"\bE\b", r"-1e\+?0?6|-1000000"]),
    ("rho-zero", edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho 0 E 1e6 nu 0.3"), [r"\brho\b", r"> 0"]),
    ("rho-negative", edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho -5 E 1e6 nu 0.3"), [r"\brho\b", r"-5"]),
    ("mu-kappa-and-E", edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho 1000 E 1e6 nu 0.3 mu 1e5 kappa 1e6"),
     [r"E nu", r"mu kappa"]),
    # numerical settings
    ("hratio-1", edit(BASE, "pair_style", "pair_style      pfsph hratio 1.0"), [r"hratio", r"got 1"]),
    ("hratio-0.5", edit(BASE, "pair_style", "pair_style      pfsph hratio 0.5"), [r"hratio", r"0\.5"]),
    ("h-negative", edit(BASE, "pair_style", "pair_style      pfsph h -0.1"), [r"\bh\b", r"-0\.1"]),
    ("stretch-below-1", edit(BASE, "pair_style", "pair_style      pfsph stretch 0.9"), [r"stretch", r"0\.9"]),
    ("cfl-zero", edit(BASE, "fix             step", "fix             step all pfsph/integrate cfl 0"), [r"cfl", r"> 0"]),
    ("cfl-negative", edit(BASE, "fix             step", "fix             step all pfsph/integrate cfl -0.3"), [r"cfl", r"-0\.3"]),
    ("cfl-unstable", edit(BASE, "fix             step", "fix             step all pfsph/integrate cfl 5"), [r"cfl", r"stability"]),
    ("kappa4-negative", edit(BASE, "fix             step", "fix             step all pfsph/integrate kappa4 -0.01"),
     [r"kappa4", r"-0\.01"]),
    # wrong host settings and combinations
    ("run-style-respa", before_run(BASE, "run_style       respa 2 2"), [r"respa"]),
    ("units-metal", edit(BASE, "units", "units           metal"), [r"units metal"]),
    ("no-pair-coeff", edit(BASE, "pair_coeff", ""), [r"pair.?coeff"]),
    ("integrate-group", edit(BASE, "fix             step", "fix             step base pfsph/integrate"),
     [r"pfsph/integrate", r"group all", r"\bbase\b"]),
    ("two-integrators", before_run(BASE, "fix             extra all nve"), [r"nve", r"integrat"]),
    ("symmetry-axis", before_run(BASE, "fix             sym all pfsph/symmetry w 0.0"), [r"pfsph/symmetry", r"axis", r"\bw\b"]),
]


def _check_error(output: str, patterns):
    errs = error_lines(output)
    assert errs, "no ERROR line in the output:\n" + output[-3000:]
    assert any(ln.startswith("ERROR:") or ln.startswith("ERROR on proc") for ln in errs)
    text = "\n".join(errs)
    for pat in patterns:
        assert re.search(pat, text, re.I), f"ERROR does not name {pat!r}:\n{text}"
    assert "Segmentation" not in output and "Abort" not in output.replace("MPI_Abort", "")


def test_base_deck_runs(tmp_path):
    """The unmodified deck is good: every failure below is due to its one edit."""
    rc, out = run_lmp(BASE, cwd=tmp_path, timeout=60)
    assert rc == 0, out[-3000:]
    assert not error_lines(out)
    assert read_thermo(out)[-1]["Step"][-1] == 5


@pytest.mark.parametrize("deck,patterns", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_setting_out_of_process(tmp_path, deck, patterns):
    rc, out = run_lmp(deck, cwd=tmp_path, timeout=60)
    assert rc != 0, "the bad deck ran to the end:\n" + out[-3000:]
    _check_error(out, patterns)


def test_bad_setting_on_two_ranks(tmp_path):
    """An error raised during init on every rank ends an MPI job cleanly (no hang)."""
    deck = edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho 1000 E 1e6 nu 0.5")
    rc, out = run_lmp(deck, np=2, cwd=tmp_path, timeout=60)
    assert rc != 0
    _check_error(out, [r"\bnu\b"])
    deck = before_run(BASE, "fix             extra all nve")
    rc, out = run_lmp(deck, np=2, cwd=tmp_path / "b", timeout=60)
    assert rc != 0
    _check_error(out, [r"nve"])


PY_CASES = ["pair-style-keyword", "nu-0.5", "hratio-1", "kappa4-negative", "two-integrators",
            "run-style-respa", "integrate-group"]


@pytest.mark.parametrize("case", PY_CASES)
def test_bad_setting_python(lmp, case):
    deck, patterns = {c[0]: c[1:] for c in CASES}[case]
    with pytest.raises(Exception) as exc:
        for line in deck.splitlines():
            lmp.command(line)
    msg = str(exc.value)
    assert msg.startswith("ERROR:"), msg
    for pat in patterns:
        assert re.search(pat, msg, re.I), f"{pat!r} not in {msg!r}"
    # the instance is still usable after the exception
    lmp.command("variable ok equal 42")
    assert lmp.extract_variable("ok") == 42.0
