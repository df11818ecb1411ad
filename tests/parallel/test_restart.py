"""Restart continuation: N steps, write_restart, then in a new process read_restart, re-specify
pair_style / pair_coeff / fixes / computes and run M steps; the result must equal an
uninterrupted N+M run.  Also across rank counts (written on 2 ranks, read on 1 and 3; written on
1, read on 2).

Measured: with time-independent boundary conditions the continuation is bitwise identical.  With
a prescribed velocity that depends on ``time`` it is not bitwise: after read_restart LAMMPS
evaluates time as atime + (step - atimestep) dt with atime = t_N from the file instead of
step * dt, which differs in the last bit (a LAMMPS property, not pfsph's); the state then agrees
to 2.2e-13 relative (asserted <= 1e-12).
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import DECKS, run_lmp, write_block_data
from pfsph.io import error_lines, read_dump, read_thermo

DECK = DECKS / "foundation_restart.lmp"
N = (10, 4, 4)  # 160 particles, a column along x
DX = 0.1
BOX = ((-0.3, 1.6), (-0.5, 0.9), (-0.5, 0.9))
NFIRST, NSECOND = 60, 60

REFERENCE_COLUMNS = ["c_s[1]", "c_s[2]", "c_s[3]", "c_s[4]", "c_s[5]", "c_s[6]"]
STATE_COLUMNS = ["x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz"] + [f"f_PFSPH_STATE[{k}]" for k in range(1, 10)]


@pytest.fixture(scope="module")
def restart_case(tmp_path_factory):
    base = tmp_path_factory.mktemp("restart")
    data = base / "column.data"
    write_block_data(data, N, DX, box=BOX, mass=1.0)
    cache = {}

    def run(mode, np_=1, tag="", restart=None, **extra):
        key = (mode, np_, tag, str(restart), tuple(sorted(extra.items())))
        if key in cache:
            return cache[key]
        wd = base / f"{mode}_np{np_}_{tag}_{len(cache)}"
        wd.mkdir()
        v = {
            "mode": mode,
            "data": data,
            "nfirst": NFIRST,
            "nsecond": NSECOND,
            "restart": restart or (wd / "state.restart"),
        }
        v.update(extra)
        rc, out = run_lmp(DECK, np=np_, vars=v, cwd=wd, timeout=120)
        assert rc == 0 and not error_lines(out), f"{mode} np {np_} failed (rc {rc}):\n{out[-3000:]}"
        res = {"out": out, "dir": wd, "restart": v["restart"]}
        if mode != "first":
            res["final"] = read_dump(wd / "final.dump")[0].sorted("id")
        cache[key] = res
        return res

    return run


def _compare(a, b, exact=True, rtol=0.0):
    """Column-by-column comparison of two ID-sorted frames; returns {column: max rel diff}."""
    assert np.array_equal(a.col("id"), b.col("id"))
    for c in REFERENCE_COLUMNS:
        assert np.array_equal(a.col(c), b.col(c)), f"reference column {c} changed by the restart"
    diffs = {}
    for c in STATE_COLUMNS:
        x, y = a.col(c), b.col(c)
        diffs[c] = float(np.max(np.abs(x - y)) / max(np.max(np.abs(y)), 1e-300))
    if exact:
        bad = {c: d for c, d in diffs.items() if d != 0.0}
        assert not bad, f"restart continuation is not bitwise identical: {bad}"
    else:
        assert max(diffs.values()) <= rtol, diffs
    return diffs


def _continue(run, np_write, np_read, **extra):
    first = run("first", np_write, **extra)
    assert first["restart"].is_file()
    second = run("second", np_read, tag=f"w{np_write}", restart=first["restart"], **extra)
    out = second["out"]
    # the state comes from the file: the bonds are not rebuilt, the run continues at step N
    assert "reference bonds built" not in out
    # every bond vector in the file (written from the reference positions,
    # docs/fix_pfsph_state.md) are those recomputed after the read, to the bit
    assert out.count("pfsph: the reference bond vectors are recomputed") == 1
    th = read_thermo(out)[-1]
    assert th["Step"][0] == NFIRST and th["Step"][-1] == NFIRST + NSECOND
    return second


def test_uninterrupted_run_is_sane(restart_case):
    full = restart_case("full", 1)
    fr = full["final"]
    th = read_thermo(full["out"])[-1]
    assert th["Step"][-1] == NFIRST + NSECOND
    assert th["c_e[2]"][-1] > 10.0  # the column is strained
    assert 0.8 < th["c_e[10]"].min() < 1.0
    # the clamp holds and the tip is pulled with vx = 1.5
    x0 = fr.col("c_s[1]")
    assert np.all(fr.col("vx")[x0 < 0.1] == 0.0)
    assert np.all(fr.col("vx")[x0 > 0.9] == 1.5)
    assert not np.allclose(fr.cols("f_PFSPH_STATE["), np.eye(3).ravel(), atol=1e-3)


@pytest.mark.parametrize(
    "np_write,np_read",
    [(1, 1), *(pytest.param(*c, marks=pytest.mark.mpi) for c in ((2, 1), (2, 3), (1, 2)))],
    ids=["1to1", "2to1", "2to3", "1to2"],
)
def test_restart_bitwise(restart_case, np_write, np_read):
    full = restart_case("full", 1)
    second = _continue(restart_case, np_write, np_read)
    _compare(second["final"], full["final"], exact=True)
    # the thermo totals (sums in local-atom order, which a restart reshuffles) agree to round-off
    tf, ts = read_thermo(full["out"])[-1], read_thermo(second["out"])[-1]
    for c in ("Time", "c_e[1]", "c_e[2]", "c_e[3]", "c_e[10]"):
        assert ts[c][-1] == pytest.approx(tf[c][-1], rel=1e-13, abs=0.0)


def test_restart_time_dependent_bc(restart_case):
    """Prescribed velocity 1.5 + 0.5 sin(60 t): LAMMPS's time after a restart differs in the last
    bit (it is atime + n dt instead of N dt), so the continuation is compared to 1e-12 relative
    (measured: 4.4e-14 in v without the D2 sensor, 2.2e-13 with it: the switch is quadratic in
    the sensor and amplifies the last-bit difference)."""
    extra = {"amp": 0.5}
    full = restart_case("full", 1, **extra)
    second = _continue(restart_case, 1, 1, **extra)
    _compare(second["final"], full["final"], exact=False, rtol=1e-12)
    # the amplitude reached the particles: the tip velocity follows the variable
    tf = read_thermo(full["out"])[-1]
    t_end = tf["Time"][-1]
    x0 = full["final"].col("c_s[1]")
    assert np.allclose(full["final"].col("vx")[x0 > 0.9], 1.5 + 0.5 * np.sin(60.0 * t_end), rtol=1e-12)


_STRUCK = """units si
dimension 3
boundary f f f
atom_modify map array
lattice sc 0.1
region box block -1 40 -1 4 -1 4
create_box 1 box
region bar block 0 15.5 0 3.5 0 3.5
create_atoms 1 region bar
mass 1 1.0
"""
_STYLES = """pair_style pfsph hratio 1.3
pair_coeff * * neohookean rho 1000 E 1e6 nu 0.3
neighbor 0.03 bin
neigh_modify every 1 delay 0 check yes
fix step all pfsph/integrate
"""
_DUMP = "write_dump all custom {} id x y z vx vy vz modify sort id format float %.17g\n"


def test_a_restart_after_a_velocity_change_continues_as_the_run_would(tmp_path):
    """docs/fix_pfsph_integrate.md, "Restart": between runs a restart file holds the leapfrog's
    kept force with the state it was kept with. After a `velocity` command the reading run then
    evaluates the force again, as the next run in the same process does (before: it took the
    stale force back, 6e-3 relative in v after 150 steps). A file written right after
    read_restart, with no run, continues the same way (before: it held no force at all)."""
    start = _STRUCK + (
        "region left block INF 0.05 INF INF INF INF units box\ngroup left region left\n"
        "velocity all set 1.5 0 0 units box\nvelocity left set -1.5 0 0 units box\n"
    )
    decks = {
        "a": start + _STYLES + "run 150\nvelocity left set -2.5 0 0 units box\nrun 150\n" + _DUMP.format("a.dump"),
        "b1": start + _STYLES + "run 150\nvelocity left set -2.5 0 0 units box\nwrite_restart s1.restart\n",
        "b2": "units si\nread_restart s1.restart\n" + _STYLES + "run 150\n" + _DUMP.format("b.dump"),
        "c1": "units si\nread_restart s1.restart\n" + _STYLES + "write_restart s2.restart\n",
        "c2": "units si\nread_restart s2.restart\n" + _STYLES + "run 150\n" + _DUMP.format("c.dump"),
    }
    outs = {}
    for name, deck in decks.items():
        (tmp_path / f"{name}.in").write_text(deck)
        rc, out = run_lmp(tmp_path / f"{name}.in", cwd=tmp_path, timeout=60)
        assert rc == 0 and not error_lines(out), out[-3000:]
        outs[name] = out
    msg = "pfsph/integrate: x, v or F changed since the last run"
    assert all(msg in outs[k] for k in ("a", "b2", "c2"))
    frames = {k: read_dump(tmp_path / f"{k}.dump")[0].sorted("id") for k in ("a", "b", "c")}
    for c in ("x", "y", "z", "vx", "vy", "vz"):
        assert np.array_equal(frames["a"].col(c), frames["b"].col(c)), c
        assert np.array_equal(frames["a"].col(c), frames["c"].col(c)), c
