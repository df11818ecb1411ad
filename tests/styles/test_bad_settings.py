"""Bad input gives a clean ``ERROR:`` that names the offending command, keyword or value.

Each case edits a small deck that runs fine as is (checked by ``test_base_deck_runs``), runs it
out of process and asserts: non-zero exit status, a line starting with "ERROR", and that the
error names the keyword / value.  A few cases are repeated in-process to check that the Python
module raises an exception whose text starts with "ERROR:" and that the instance stays usable.
"""

from __future__ import annotations

import re

import pytest

from conftest import run_lmp
from pfsph.io import error_lines, read_thermo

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


BASE2D = """\
units           si
dimension       2
boundary        s s p
atom_modify     map array
lattice         sq 0.1
region          body block 0 0.4 0 0.4 -0.05 0.05 units box
create_box      1 body
create_atoms    1 region body
mass            1 10.0
pair_style      pfsph
pair_coeff      * * neohookean rho 1000 E 1e6 nu 0.3
neighbor        0.02 bin
fix             step all pfsph/integrate
compute         e all pfsph/global
thermo_style    custom step c_e[3] c_e[10]
"""

#: material files written next to each deck (MATDIR in a deck is replaced by their folder)
MATERIAL_FILES = {
    "cgs.pfsph": "units cgs\nmodel neohookean\nrho 1000\nE 1e6\nnu 0.3\n",
    "nounits.pfsph": "# no units line\nmodel neohookean\nrho 1000\nE 1e6\nnu 0.3\n",
    "badkey.pfsph": "units si\nmodel neohookean\nrho 1000\nyoungs 1e6\nnu 0.3\n",
}


def materialise(deck: str, folder) -> str:
    """Write the material files into ``folder`` and put its path into the deck."""
    if "MATDIR" in deck:
        for name, text in MATERIAL_FILES.items():
            (folder / name).write_text(text)
        deck = deck.replace("MATDIR", str(folder))
    return deck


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
    (
        "pair-style-keyword",
        edit(BASE, "pair_style", "pair_style      pfsph hratio 1.3 bogus 2"),
        [r"pair_style pfsph", r"unknown keyword bogus"],
    ),
    (
        "pair-coeff-keyword",
        edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho 1000 E 1e6 nu 0.3 bogus 1"),
        [r"pair_coeff", r"bogus"],
    ),
    (
        "pair-coeff-model",
        edit(BASE, "pair_coeff", "pair_coeff      * * rubber rho 1000 E 1e6 nu 0.3"),
        [r"pair_coeff", r"rubber"],
    ),
    (
        "integrate-keyword",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate bogus 1"),
        [r"pfsph/integrate", r"unknown keyword bogus"],
    ),
    (
        "integrate-scheme",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate scheme euler"),
        [r"scheme", r"euler"],
    ),
    # LAMMPS's per-atom tallies, which the pair style does not fill (they would read zeros)
    (
        "compute-pe-atom",
        before_run(BASE, "compute pea all pe/atom\ndump d all custom 5 d.txt id c_pea"),
        [r"no per-atom energy", r"compute pe/atom", r"pfsph/atom energy"],
    ),
    (
        "compute-stress-atom",
        before_run(BASE, "compute sta all stress/atom NULL\ndump d all custom 5 d.txt id c_sta[1]"),
        [r"no per-atom virial", r"compute stress/atom", r"pfsph/atom"],
    ),
    (
        "compute-atom-keyword",
        edit(BASE, "compute         s", "compute         s all pfsph/atom pressure bogus"),
        [r"pfsph/atom", r"unknown keyword bogus"],
    ),
    (
        "compute-global-keyword",
        edit(BASE, "compute         e", "compute         e all pfsph/global bogus"),
        [r"pfsph/global", r"bogus"],
    ),
    (
        "velocity-keyword",
        edit(BASE, "fix             clamp", "fix             clamp base pfsph/velocity 0 0 0 bogus"),
        [r"pfsph/velocity", r"bogus"],
    ),
    # material values
    ("nu-0.5", edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho 1000 E 1e6 nu 0.5"), [r"\bnu\b", r"0\.5"]),
    ("nu-0.7", edit(BASE, "pair_coeff", "pair_coeff      * * linear rho 1000 E 1e6 nu 0.7"), [r"\bnu\b", r"0\.7"]),
    ("E-zero", edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho 1000 E 0 nu 0.3"), [r"\bE\b", r"> 0"]),
    (
        "E-negative",
        edit(BASE, "pair_coeff", "pair_coeff      * * linear rho 1000 E -1e6 nu 0.3"),
        [r"\bE\b", r"-1e\+?0?6|-1000000"],
    ),
    ("rho-zero", edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho 0 E 1e6 nu 0.3"), [r"\brho\b", r"> 0"]),
    (
        "rho-negative",
        edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho -5 E 1e6 nu 0.3"),
        [r"\brho\b", r"-5"],
    ),
    (
        "mu-kappa-and-E",
        edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho 1000 E 1e6 nu 0.3 mu 1e5 kappa 1e6"),
        [r"E nu", r"mu kappa"],
    ),
    # numerical settings
    ("hratio-1", edit(BASE, "pair_style", "pair_style      pfsph hratio 1.0"), [r"hratio", r"got 1"]),
    ("hratio-0.5", edit(BASE, "pair_style", "pair_style      pfsph hratio 0.5"), [r"hratio", r"0\.5"]),
    ("h-negative", edit(BASE, "pair_style", "pair_style      pfsph h -0.1"), [r"\bh\b", r"-0\.1"]),
    ("stretch-below-1", edit(BASE, "pair_style", "pair_style      pfsph stretch 0.9"), [r"stretch", r"0\.9"]),
    (
        "cfl-zero",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate cfl 0"),
        [r"cfl", r"> 0"],
    ),
    (
        "cfl-negative",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate cfl -0.3"),
        [r"cfl", r"-0\.3"],
    ),
    (
        "cfl-unstable",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate cfl 5"),
        [r"cfl", r"stability"],
    ),
    (
        "kappa4-negative",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate kappa4 -0.01"),
        [r"kappa4", r"-0\.01"],
    ),
    # a word where a number belongs: the error names the keyword (not LAMMPS's generic message)
    (
        "sensor-not-a-number",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate sensor abc"),
        [r"pfsph/integrate: sensor must be a number in \(0, 1\], got abc"],
    ),
    (
        "body-not-a-number",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate body a 0 0"),
        [r"pfsph/integrate: body must be three numbers gx gy gz, got a"],
    ),
    # wrong host settings and combinations
    ("run-style-respa", before_run(BASE, "run_style       respa 2 2"), [r"respa"]),
    ("units-metal", edit(BASE, "units", "units           metal"), [r"units metal"]),
    ("no-pair-coeff", edit(BASE, "pair_coeff", ""), [r"pair.?coeff"]),
    (
        "integrate-group",
        edit(BASE, "fix             step", "fix             step base pfsph/integrate"),
        [r"pfsph/integrate", r"group all", r"\bbase\b"],
    ),
    ("two-integrators", before_run(BASE, "fix             extra all nve"), [r"nve", r"integrat"]),
    (
        "particles-on-top-of-each-other",
        edit(BASE, "create_atoms", "create_atoms    1 region body\ncreate_atoms    1 single 0.1 0.1 0.1 units box"),
        [r"2 particle\(s\) have a neighbour closer than a quarter of the spacing", r"on top of each other"],
    ),
    (
        "pair-hybrid-overlay",
        edit(
            edit(BASE, "pair_style", "pair_style      hybrid/overlay pfsph hratio 1.3 soft 0.09"),
            "pair_coeff",
            "pair_coeff      * * pfsph neohookean rho 1000 E 1e6 nu 0.3\npair_coeff      * * soft 1.0",
        ),
        [r"sub-style of pair_style hybrid/overlay", r"fix wall/region"],
    ),
    (
        "pF-with-fix-nve-only",
        BASE.replace("fix             step all pfsph/integrate\n", "fix             step all nve\n"),
        [r"formulation pF needs fix pfsph/integrate", r"\(nve\)"],
    ),
    (
        "fix-move",
        before_run(BASE, "fix             spin all move rotate 0 0 0 0 0 1 1.0"),
        [r"\(move\)", r"fix pfsph/velocity"],
    ),
    (
        "symmetry-axis",
        before_run(BASE, "fix             sym all pfsph/symmetry w 0.0"),
        [r"pfsph/symmetry", r"axis", r"\bw\b"],
    ),
    # ---- wrong argument counts of every style
    (
        "pair-style-hratio-no-value",
        edit(BASE, "pair_style", "pair_style      pfsph hratio"),
        [r"pair_style pfsph", r"hratio", r"missing argument"],
    ),
    (
        "pair-coeff-types-only",
        edit(BASE, "pair_coeff", "pair_coeff      * *"),
        [r"pair_coeff", r"pfsph", r"missing argument"],
    ),
    (
        "pair-coeff-nu-no-value",
        edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho 1000 E 1e6 nu"),
        [r"pair_coeff", r"\bnu\b", r"no value"],
    ),
    (
        "integrate-cfl-no-value",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate cfl"),
        [r"pfsph/integrate", r"\bcfl\b", r"missing argument"],
    ),
    (
        "integrate-body-two-values",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate body 0 0"),
        [r"pfsph/integrate", r"\bbody\b", r"missing argument"],
    ),
    (
        "velocity-two-values",
        edit(BASE, "fix             clamp", "fix             clamp base pfsph/velocity 0 0"),
        [r"pfsph/velocity", r"missing argument"],
    ),
    (
        "velocity-four-values",
        edit(BASE, "fix             clamp", "fix             clamp base pfsph/velocity 0 0 0 0"),
        [r"pfsph/velocity", r"unknown keyword 0"],
    ),
    (
        "symmetry-no-coord",
        before_run(BASE, "fix             sym all pfsph/symmetry x"),
        [r"pfsph/symmetry", r"missing argument"],
    ),
    (
        "symmetry-type-no-value",
        before_run(BASE, "fix             sym all pfsph/symmetry x -0.05 type"),
        [r"pfsph/symmetry", r"\btype\b"],
    ),
    (
        "compute-global-extra-arg",
        edit(BASE, "compute         e", "compute         e all pfsph/global 1"),
        [r"pfsph/global", r"unknown keyword 1"],
    ),
    (
        "compute-atom-no-keyword",
        edit(BASE, "compute         s", "compute         s all pfsph/atom"),
        [r"pfsph/atom", r"at least one keyword"],
    ),
    ("set-no-keyword", BASE + "pfsph/set all\n", [r"pfsph/set", r"missing argument"]),
    ("set-no-value", BASE + "pfsph/set all Fxx\n", [r"pfsph/set", r"missing argument"]),
    ("state-with-args", before_run(BASE, "fix             st all PFSPH_STATE 1"), [r"PFSPH_STATE", r"no arguments"]),
    # ---- non-numeric values (LAMMPS's own parser message names the value)
    ("hratio-text", edit(BASE, "pair_style", "pair_style      pfsph hratio abc"), [r"floating point", r"'abc'"]),
    (
        "nu-text",
        edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho 1000 E 1e6 nu abc"),
        [r"floating point", r"'abc'"],
    ),
    (
        "E-nan-text",
        edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho 1000 E nan nu 0.3"),
        [r"floating point", r"'nan'"],
    ),
    (
        "cfl-text",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate cfl fast"),
        [r"pfsph/integrate: cfl must be a number > 0, got fast"],
    ),
    (
        "velocity-text",
        edit(BASE, "fix             clamp", "fix             clamp base pfsph/velocity 0 abc 0"),
        [r"floating point", r"'abc'"],
    ),
    (
        "symmetry-coord-text",
        before_run(BASE, "fix             sym all pfsph/symmetry x abc"),
        [r"floating point", r"'abc'"],
    ),
    ("set-value-text", BASE + "pfsph/set all Fxx abc\n", [r"floating point", r"'abc'"]),
    # ---- values out of range
    (
        "nu-below-minus-1",
        edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho 1000 E 1e6 nu -1.5"),
        [r"\bnu\b", r"\(-1, 0\.5\)", r"-1\.5"],
    ),
    (
        "nu-minus-1",
        edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho 1000 E 1e6 nu -1"),
        [r"\bnu\b", r"got -1\b"],
    ),
    ("nu-missing", edit(BASE, "pair_coeff", "pair_coeff      * * neohookean rho 1000 E 1e6"), [r"\bnu\b", r"missing"]),
    (
        "no-model",
        edit(BASE, "pair_coeff", "pair_coeff      * * rho 1000 E 1e6 nu 0.3"),
        [r"pair_coeff", r"material model", r"got rho"],
    ),
    (
        "kappa2-negative",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate kappa2 -1"),
        [r"kappa2", r">= 0", r"-1"],
    ),
    (
        "sensor-zero",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate sensor 0"),
        [r"sensor", r"\(0, 1\]", r"got 0"],
    ),
    (
        "sensor-above-1",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate sensor 1.5"),
        [r"sensor", r"1\.5"],
    ),
    (
        "angmom-maybe",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate angmom maybe"),
        [r"angmom", r"yes or no", r"maybe"],
    ),
    (
        "cfl-rk2-0.7",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate scheme rk2 cfl 0.7"),
        [
            r"cfl 0\.7 is not stable",
            r"scheme rk2",
            r"largest stable cfl is 0\.[1-6]",
            r"or use scheme verlet \(largest stable cfl 0\.[7-9]\d*\)",
        ],
    ),
    (
        "cfl-verlet-1.2",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate cfl 1.2"),
        # no other scheme is stable at 1.2 either: none is suggested
        [r"cfl 1\.2 is not stable", r"scheme verlet", r"largest stable cfl is 0\.\d+", r"lower it \(docs/choosing"],
    ),
    (
        "cfl-rk3-1.2",
        edit(BASE, "fix             step", "fix             step all pfsph/integrate scheme rk3 cfl 1.2"),
        [r"cfl 1\.2 is not stable", r"scheme rk3", r"largest stable cfl is 0\.\d+"],
    ),
    (
        "timestep-above-limit",
        edit(BASE, "fix             step", "timestep 0.01\nfix             step all pfsph/integrate"),
        [r"timestep 0\.01 \(dt c_p / h = \d", r"not stable", r"largest stable timestep is 0\.00\d+"],
    ),
    ("hratio-5", edit(BASE, "pair_style", "pair_style      pfsph hratio 5"), [r"hratio", r"\(1, 4\]", r"got 5"]),
    ("dim-4", edit(BASE, "pair_style", "pair_style      pfsph dim 4"), [r"\bdim\b", r"got 4"]),
    ("dim-2-in-3d-box", edit(BASE, "pair_style", "pair_style      pfsph dim 2"), [r"dim 2", r"dimension 2"]),
    (
        "dim-1-not-a-line",
        edit(
            edit(BASE, "pair_style", "pair_style      pfsph dim 1"),
            "pair_coeff",
            "pair_coeff      * * linear rho 1000 E 1e6",
        ),
        [r"dim 1", r"one line along x", r"spread"],
    ),
    ("correction-foo", edit(BASE, "pair_style", "pair_style      pfsph correction foo"), [r"correction", r"\bfoo\b"]),
    (
        "formulation-foo",
        edit(BASE, "pair_style", "pair_style      pfsph formulation foo"),
        [r"formulation", r"\bfoo\b"],
    ),
    (
        "symmetry-type-foo",
        before_run(BASE, "fix             sym all pfsph/symmetry x -0.05 type foo"),
        [r"pfsph/symmetry", r"\btype\b", r"\bfoo\b"],
    ),
    # ---- material files
    (
        "material-file-wrong-units",
        edit(BASE, "pair_coeff", "pair_coeff      * * file MATDIR/cgs.pfsph"),
        [r"pair_coeff", r"cgs\.pfsph", r"units cgs", r"units si"],
    ),
    (
        "material-file-no-units",
        edit(BASE, "pair_coeff", "pair_coeff      * * file MATDIR/nounits.pfsph"),
        [r"pair_coeff", r"nounits\.pfsph", r"must start with 'units", r"found model"],
    ),
    (
        "material-file-missing",
        edit(BASE, "pair_coeff", "pair_coeff      * * file MATDIR/none.pfsph"),
        [r"pair_coeff", r"cannot open material file", r"none\.pfsph"],
    ),
    (
        "material-file-bad-keyword",
        edit(BASE, "pair_coeff", "pair_coeff      * * file MATDIR/badkey.pfsph"),
        [r"badkey\.pfsph|material keyword", r"youngs"],
    ),
    (
        "model-before-file",
        edit(BASE, "pair_coeff", "pair_coeff      * * neohookean file rubber.pfsph"),
        [r"pair_coeff", r"unknown keyword file"],
    ),
    # ---- host settings, order of commands, groups
    ("units-real", edit(BASE, "units", "units           real"), [r"pair_style pfsph", r"units real"]),
    (
        "velocity-without-integrate",
        edit(BASE, "fix             step", ""),
        [r"pfsph/velocity", r"needs fix pfsph/integrate"],
    ),
    (
        "two-pfsph-integrators",
        before_run(BASE, "fix             step2 all pfsph/integrate"),
        [r"pfsph/integrate", r"step2", r"exactly one time integrator"],
    ),
    ("no-pair-style", edit(edit(BASE, "pair_style", ""), "pair_coeff", ""), [r"needs pair_style pfsph"]),
    (
        "velocity-missing-group",
        edit(BASE, "fix             clamp", "fix             clamp nogroup pfsph/velocity 0 0 0"),
        [r"group", r"nogroup"],
    ),
    (
        "compute-atom-missing-group",
        edit(BASE, "compute         s", "compute         s nogroup pfsph/atom J"),
        [r"group", r"nogroup", r"pfsph/atom"],
    ),
    (
        "velocity-missing-variable",
        edit(BASE, "fix             clamp", "fix             clamp base pfsph/velocity v_nope 0 0"),
        [r"pfsph/velocity", r"variable nope does not exist"],
    ),
    (
        "velocity-atom-variable",
        edit(
            BASE, "fix             clamp", "variable        a atom x\nfix             clamp base pfsph/velocity v_a 0 0"
        ),
        [r"pfsph/velocity", r"variable a", r"equal-style"],
    ),
    ("state-group", before_run(BASE, "fix             st base PFSPH_STATE"), [r"PFSPH_STATE", r"group all"]),
    # ---- pfsph/set
    (
        "set-before-run-0",
        before_run(BASE, "pfsph/set       all Fxx 1.01"),
        [r"pfsph/set", r"reference configuration does not exist", r"run 0"],
    ),
    ("set-missing-group", BASE + "pfsph/set nogroup Fxx 1\n", [r"pfsph/set", r"group nogroup"]),
    ("set-bad-keyword", BASE + "pfsph/set all Fqq 1\n", [r"pfsph/set", r"unknown keyword Fqq"]),
    ("set-F-foo", BASE + "pfsph/set all F foo\n", [r"pfsph/set", r"positions", r"\bfoo\b"]),
    ("set-missing-variable", BASE + "pfsph/set all Fxx v_nope\n", [r"pfsph/set", r"variable nope"]),
    (
        "set-equal-variable",
        BASE + "variable q equal 1\npfsph/set all Fxx v_q\n",
        [r"pfsph/set", r"variable q", r"atom-style"],
    ),
    ("set-outside-dim-2", BASE2D + "run 0\npfsph/set all Fxz 0.5\n", [r"pfsph/set", r"Fxz", r"dim 2"]),
    ("set-Fzz-in-dim-2", BASE2D + "run 0\npfsph/set all Fzz 2\n", [r"pfsph/set", r"Fzz", r"dim 2"]),
    # ---- symmetry planes
    (
        "symmetry-both-sides",
        before_run(BASE, "fix             sym all pfsph/symmetry x 0.2"),
        [r"pfsph/symmetry", r"both sides", r"x = 0\.2"],
    ),
    (
        "symmetry-group",
        before_run(BASE, "fix             sym base pfsph/symmetry x -0.05"),
        [r"pfsph/symmetry", r"group all", r"\bbase\b"],
    ),
    (
        "symmetry-three-planes",
        before_run(
            BASE, "fix s1 all pfsph/symmetry x -0.05\nfix s2 all pfsph/symmetry x 0.45\nfix s3 all pfsph/symmetry x 0.5"
        ),
        [r"pfsph/symmetry", r"at most two", r"axis x"],
    ),
    (
        "symmetry-same-plane",
        before_run(BASE, "fix s1 all pfsph/symmetry x -0.05\nfix s2 all pfsph/symmetry x -0.05"),
        [r"pfsph/symmetry", r"same position", r"axis x"],
    ),
    (
        "symmetry-angmom-yes",
        edit(
            before_run(BASE, "fix             sym all pfsph/symmetry x -0.05"),
            "fix             step",
            "fix             step all pfsph/integrate angmom yes",
        ),
        [r"angmom yes", r"pfsph/symmetry"],
    ),
    (
        "symmetry-antisymmetric-removed",
        before_run(BASE, "fix             sym all pfsph/symmetry x -0.05 type antisymmetric"),
        [r"type antisymmetric was removed", r"pfsph/velocity"],
    ),
    ("symmetry-z-in-2d", BASE2D + "fix s all pfsph/symmetry z 0.0\nrun 5\n", [r"pfsph/symmetry", r"axis z", r"2D"]),
    (
        "symmetry-periodic-axis",
        BASE.replace("boundary        s s s", "boundary        p s s")
        .replace(
            "region          body block 0 0.4",
            "region          box block -1 1.4 0 0.4 0 0.4 units box\nregion          body block 0 0.4",
        )
        .replace("create_box      1 body", "create_box      1 box")
        .replace("run             5\n", "fix             sym all pfsph/symmetry x -0.05\nrun             5\n"),
        [r"pfsph/symmetry", r"periodic", r"\bx\b"],
    ),
    (
        "symmetry-added-after-first-run",
        BASE + "fix             sym all pfsph/symmetry x -0.05\nrun 5\n",
        [r"pfsph/symmetry", r"mirror planes \[ \]", r"x=-0\.05"],
    ),
    # ---- changes after the first run
    (
        "hratio-changed-after-run",
        BASE + "pair_style pfsph hratio 1.5\npair_coeff * * neohookean rho 1000 E 1e6 nu 0.3\nrun 5\n",
        [r"pair_style pfsph", r"h = 0\.15", r"cannot change"],
    ),
    (
        "dim-changed-after-run",
        BASE + "pair_style pfsph dim 1\npair_coeff * * linear rho 1000 E 1e6\nrun 5\n",
        [r"dim 3", r"dim 1"],
    ),
    (
        "periodic-box-too-small",
        BASE.replace("boundary        s s s", "boundary        p s s").replace("hratio 1.3", "hratio 3.9"),
        [r"twice", r"periodic box is smaller"],
    ),
    # ---- LAMMPS commands that cannot work with pfsph
    ("minimize", BASE.replace("run             5\n", "minimize 1e-8 1e-8 100 100\n"), [r"minimize", r"fix viscous"]),
    ("write-data", BASE + "write_data out.data\n", [r"write_data", r"write_restart"]),
    (
        "two-planes-one-axis",
        BASE.replace(
            "run             5\n", "fix s1 all pfsph/symmetry x -0.05\nfix s2 all pfsph/symmetry x 0.15\nrun 5\n"
        )
        .replace("region          body block 0 0.4", "region          body block 0 0.1")
        .replace("neighbor        0.02 bin", "neighbor        0.02 nsq"),
        [r"pfsph/symmetry", r"closer than the kernel support", r"x = -0\.05", r"x = 0\.15"],
    ),
    (
        "isolated-particles",
        BASE.replace("boundary        s s s", "boundary        f f f")
        .replace(
            "create_box      1 body", "region          big block 0 0.4 0 0.4 0 3.0 units box\ncreate_box      1 big"
        )
        .replace(
            "create_atoms    1 region body",
            "create_atoms    1 region body\n"
            "create_atoms    1 single 0.2 0.2 2.5 units box\ncreate_atoms    1 single 0.2 0.2 2.0 units box",
        ),
        [r"kernel-correction matrix is singular", r"2 particle\(s\)", r"IDs: (82 81|81 82)"],
    ),
]


def _check_error(output: str, patterns):
    errs = error_lines(output)
    assert errs, "no ERROR line in the output:\n" + output[-3000:]
    assert any(ln.startswith("ERROR:") or ln.startswith("ERROR on proc") for ln in errs)
    text = "\n".join(errs)
    for pat in patterns:
        assert re.search(pat, text, re.I), f"ERROR does not name {pat!r}:\n{text}"
    # an error raised on one rank ends with MPICH's orderly 'Abort(1) on node N ... MPI_Abort' line
    rest = "\n".join(ln for ln in output.splitlines() if "MPI_Abort" not in ln)
    assert "Segmentation" not in rest and "Abort" not in rest


def test_base_deck_runs(tmp_path):
    """The unmodified deck is good: every failure below is due to its one edit."""
    rc, out = run_lmp(BASE, cwd=tmp_path, timeout=60)
    assert rc == 0, out[-3000:]
    assert not error_lines(out)
    assert read_thermo(out)[-1]["Step"][-1] == 5


@pytest.fixture(scope="module")
def bad_runs(tmp_path_factory):
    """All cases run up front, two at a time (the machine has 2 cores): {id: (rc, output)}."""
    from concurrent.futures import ThreadPoolExecutor

    base = tmp_path_factory.mktemp("bad")

    def one(case):
        wd = base / case[0]
        wd.mkdir()
        return case[0], tuple(run_lmp(materialise(case[1], wd), cwd=wd, timeout=60))

    with ThreadPoolExecutor(2) as ex:
        return dict(ex.map(one, CASES))


@pytest.mark.slow  # bad_runs: all the cases, ~30 s
@pytest.mark.parametrize("case,patterns", [(c[0], c[2]) for c in CASES], ids=[c[0] for c in CASES])
def test_bad_setting_out_of_process(bad_runs, case, patterns):
    rc, out = bad_runs[case]
    assert 0 < rc < 128, (
        f"exit status {rc}: " + ("the bad deck ran to the end" if rc == 0 else "a signal") + "\n" + out[-3000:]
    )
    _check_error(out, patterns)


def test_catalogue_size():
    ids = [c[0] for c in CASES]
    assert len(ids) == len(set(ids)), "duplicate case ids"
    assert len(ids) >= 40, len(ids)


@pytest.mark.mpi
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


PY_CASES = [
    "pair-style-keyword",
    "nu-0.5",
    "hratio-1",
    "kappa4-negative",
    "two-integrators",
    "run-style-respa",
    "integrate-group",
]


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


# --------------------------------------------------------------------------- decided behaviours


def test_fix_and_computes_before_pair_style_run(tmp_path):
    """The pfsph fixes and computes look for the pair style at init, not at definition: defining
    them before ``pair_style pfsph`` is allowed and gives the same run as the base deck."""
    lines = BASE.splitlines()
    pair = [ln for ln in lines if ln.startswith(("pair_style", "pair_coeff"))]
    rest = [ln for ln in lines if not ln.startswith(("pair_style", "pair_coeff"))]
    k = next(i for i, ln in enumerate(rest) if ln.startswith("thermo_style"))
    deck = "\n".join(rest[:k] + pair + rest[k:]) + "\n"
    assert deck.index("pfsph/integrate") < deck.index("pair_style")
    rc, out = run_lmp(deck, cwd=tmp_path, timeout=60)
    assert rc == 0 and not error_lines(out), out[-3000:]
    rc0, out0 = run_lmp(BASE, cwd=tmp_path / "base", timeout=60)
    assert rc0 == 0
    assert read_thermo(out)[-1]["c_e[3]"].tolist() == read_thermo(out0)[-1]["c_e[3]"].tolist()


def test_run_without_integrator_runs_and_nothing_moves(tmp_path):
    """Decision: without fix pfsph/integrate (and without pfsph/velocity, which needs it) a run is
    legal, LAMMPS warns that atoms won't move, and the body keeps its state (energy constant)."""
    deck = edit(edit(BASE, "fix             step", ""), "fix             clamp", "")
    rc, out = run_lmp(deck, cwd=tmp_path, timeout=60)
    assert rc == 0 and not error_lines(out), out[-3000:]
    assert "No fixes with time integration, atoms won't move" in out
    th = read_thermo(out)[-1]
    assert th["Step"][-1] == 5
    assert len(set(th["c_e[3]"].tolist())) == 1 and len(set(th["c_e[10]"].tolist())) == 1


def test_plane_missing_after_read_restart(tmp_path):
    """Bonds built with a mirror plane, restart without redefining the plane: an ERROR that lists
    both sets of planes (the bonds' and the current ones)."""
    first = before_run(BASE, "fix             sym all pfsph/symmetry x -0.05").replace(
        "run             5\n", "run             5\nwrite_restart   state.restart\n"
    )
    first = edit(first, "fix             step", "fix             step all pfsph/integrate angmom no")
    rc, out = run_lmp(first, cwd=tmp_path, timeout=60)
    assert rc == 0 and not error_lines(out), out[-3000:]
    second = """\
read_restart    state.restart
pair_style      pfsph hratio 1.3
pair_coeff      * * neohookean rho 1000 E 1e6 nu 0.3
neighbor        0.02 bin
fix             clamp base pfsph/velocity 0 0 0
fix             step all pfsph/integrate
run             5
"""
    rc, out = run_lmp(second, cwd=tmp_path, timeout=60)
    assert 0 < rc < 128, out[-3000:]
    _check_error(out, [r"pfsph/symmetry", r"x=-0\.05\(symmetric\)", r"planes now are \[ \]", r"read_restart"])


def test_missing_rho_is_named_missing(tmp_path):
    rc, out = run_lmp(edit(BASE, "pair_coeff", "pair_coeff      * * neohookean E 1e6 nu 0.3"), cwd=tmp_path, timeout=60)
    assert 0 < rc < 128
    _check_error(out, [r"\brho\b", r"missing|required"])
    assert "got nan" not in out


def test_guards_warn_about_the_skin_and_the_particle_volume(tmp_path):
    """Without a neighbor line (units si: skin 1 mm, 1 % of this spacing) pair pfsph warns at init
    and the integrator reports after the run how often LAMMPS rebuilt; a mass for twice the
    spacing (V eight times too large) is named.  The base deck's own settings give neither."""
    rc, out = run_lmp(BASE, cwd=tmp_path, timeout=60)
    assert rc == 0 and "WARNING" not in out, out[-2000:]
    deck = BASE.replace("neighbor        0.02 bin\n", "").replace("run             5", "run 30")
    rc, out = run_lmp(deck, cwd=tmp_path / "b", timeout=60)
    assert rc == 0, out[-2000:]
    assert re.search(r"WARNING: pair pfsph: the neighbor skin 0\.001 is 0\.01 of the particle spacing", out)
    assert re.search(r"use 'neighbor 0\.05 bin'", out)
    assert re.search(r"rebuilt the neighbour lists 30 times in 30 steps", out)
    deck = BASE.replace("mass            1 1.0", "mass            1 8.0").replace("run             5", "run 0")
    rc, out = run_lmp(deck, cwd=tmp_path / "c", timeout=60)
    assert rc == 0, out[-2000:]
    assert re.search(r"the nearest particles are 0\.5 times the spacing", out)


def test_write_data_before_the_first_run_writes_the_positions(tmp_path):
    """Before the first run there is no reference state: write_data writes the body (for read_data
    with fixed atom IDs), and the file reads back with the same particles."""
    deck = BASE.replace("run             5\n", "write_data      body.data\n")
    rc, out = run_lmp(deck, cwd=tmp_path, timeout=60)
    assert rc == 0 and not error_lines(out), out[-2000:]
    text = (tmp_path / "body.data").read_text()
    assert "125 atoms" in text
