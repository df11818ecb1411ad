"""The deformation-rate limit of the time step (fix pfsph/integrate dstrain, src/core/step_limit.h,
docs/theory.md §8).

* The punch of the seed paper: with the default limit the billet is pushed past the travel at
  which the fixed step inverted it (7.4 mm at the default cfl), without any inverted particle,
  until the limit stops the run where the billet is crushed (J near 0); without the limit it
  inverts before 8.4 mm.
* The mechanism, step by step: every step is min(base step, dstrain / the largest rate of
  deformation of the step before), and thermo time is the sum of the steps.
* Continuation: run N + run N, and a restart file read on 2 ranks, give the uninterrupted run
  bit for bit while the limit sets the step (the leapfrog's rates are those of its drift, which a
  set-up evaluation cannot give again: they are kept, and written to restart files).
* Errors name the keyword and value."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from conftest import DECKS, EXAMPLES, run_lmp
from pfsph.io import error_lines, read_dump

DECK = DECKS / "step_limit.lmp"
PUNCH = EXAMPLES / "punch" / "in.punch"


def _steps(wd: Path) -> np.ndarray:
    """steps.dat rows: step, time, dt, largest rate, min J."""
    return np.loadtxt(wd / "steps.dat")


def _run(tmp_path, name, np_=1, **v):
    wd = tmp_path / name
    wd.mkdir()
    rc, out = run_lmp(DECK, np=np_, vars=v, cwd=wd, timeout=120)
    return wd, rc, out


def test_punch_goes_past_the_inversion_of_the_fixed_step(tmp_path):
    """examples/punch at its size, to 1 ms (10 mm of travel, the billet's height)."""
    travel = {}
    for ds in ("default", "none"):
        wd = tmp_path / ds
        wd.mkdir()
        rc, out = run_lmp(PUNCH, vars={"tend": 1e-3, "extra": f"dstrain {ds}", "nthermo": 10}, cwd=wd, timeout=120)
        h = np.loadtxt(wd / "punch.dat")
        travel[ds] = 1e3 * h[-1, 6]
        errs = " ".join(error_lines(out))
        if ds == "none":
            assert "has J = det F" in errs, out[-2000:]
            continue
        # no particle inverts: the run ends where the limit would need a step below 1 % of the
        # base step (the billet crushed to J ~ 0.02), or at the end time
        assert "has J = det F" not in errs, errs
        assert not errs or re.search(r"dstrain 0\.2: particle \d+ deforms at the rate", errs), errs
        assert h[:, 5].min() > 0.0
        # the energy balance did not report energy created on the way
        assert "energy created" not in out, out[-3000:]
        assert re.search(r"the deformation-rate limit shortened \d+ of \d+ steps", out) or errs
    assert travel["none"] < 8.4, travel
    assert travel["default"] >= 9.0, travel
    # the error stops a run only when the step too small to take is to be taken: a run that ends at
    # that state (here by fix halt) ends without it
    wd = tmp_path / "halted"
    wd.mkdir()
    t_end = float(np.loadtxt(tmp_path / "default" / "punch.dat")[-1, 1])
    # (the history has 10 digits: just below its last time, above the step before)
    rc, out = run_lmp(PUNCH, vars={"tend": f"{t_end * (1 - 1e-8):.17g}", "nthermo": 10}, cwd=wd, timeout=120)
    assert rc == 0 and not error_lines(out), out[-2000:]
    assert "Fix halt condition" in out


def test_each_step_is_the_limit_of_the_step_before(tmp_path):
    """The step from t_n to t_{n+1} is min(dt_base, dstrain / rate_n, 1.25 dt_n) to the last bit,
    rate_n the largest rate of deformation at the end of step n (at the set-up for n = 0);
    thermo's dt at step n + 1 is that step.  Time is the sum of the steps, and the limit acted: some steps are
    shorter than the base step."""
    for scheme in ("verlet", "rk2"):
        ds = 0.1 if scheme == "verlet" else 0.03  # (rk2's base step is 0.4 of the leapfrog's)
        wd, rc, out = _run(tmp_path, scheme, nfirst=12, nsecond=12, scheme=scheme, extra=f"dstrain {ds}")
        assert rc == 0 and not error_lines(out), out[-3000:]
        s = _steps(wd)
        step, t, dt, rate = s[:, 0], s[:, 1], s[:, 2], s[:, 3]
        assert np.array_equal(step, np.arange(len(step)))
        # the base step: the cfl step, that of the set-up; a step is at most 1.25 times the one
        # before (src/core/step_limit.h kStepGrowth)
        base = dt[0]
        nxt, prev, last = dt[1:], rate[:-1], dt[:-1]
        want = np.minimum(np.minimum(base, ds / prev), 1.25 * last)
        assert np.array_equal(nxt, want), (scheme, np.abs(nxt - want).max())
        limited = nxt < base
        assert limited.sum() >= 3 and dt.min() < 0.7 * base, (scheme, dt / base)
        # thermo time is the sum of the steps taken (to the round-off of the sum)
        assert np.allclose(t[1:], np.cumsum(dt[1:]), rtol=1e-13, atol=0.0), scheme


def _final(wd):
    return read_dump(wd / "final.dump")[0].sorted("id")


def _same(a, b):
    assert np.array_equal(a.col("id"), b.col("id"))
    bad = {c: float(np.abs(a.col(c) - b.col(c)).max()) for c in ("x", "y", "vx", "vy", "fx", "fy")}
    bad = {c: d for c, d in bad.items() if d != 0.0}
    assert not bad, f"the continuation is not the uninterrupted run bit for bit: {bad}"


@pytest.mark.mpi
@pytest.mark.parametrize("scheme", ["verlet", "rk2"])
def test_continuation_is_bitwise_while_the_limit_acts(tmp_path, scheme):
    # (rk2's base step is 0.4 of the leapfrog's: a tighter limit acts on it in these steps)
    common = {"nfirst": 12, "nsecond": 12, "scheme": scheme, "extra": "dstrain 0.03" if scheme == "rk2" else ""}
    full, rc, out = _run(tmp_path, "full", **common, mode="full")
    assert rc == 0 and not error_lines(out), out[-3000:]
    s = _steps(full)
    # the limit sets steps on both sides of the cut
    assert (s[1:12, 2] < s[:, 2].max()).any() and (s[13:, 2] < s[:, 2].max()).any(), s[:, 2]
    split, rc, out = _run(tmp_path, "split", **common, mode="split")
    assert rc == 0 and not error_lines(out), out[-3000:]
    _same(_final(split), _final(full))
    first, rc, out = _run(tmp_path, "first", **common, mode="first")
    assert rc == 0 and not error_lines(out), out[-3000:]
    second, rc, out = _run(tmp_path, "second", np_=2, **common, mode="second", restart=first / "state.restart")
    assert rc == 0 and not error_lines(out), out[-3000:]
    _same(_final(second), _final(full))


@pytest.mark.parametrize(
    "extra, msg",
    [
        ("dstrain 1.5", "dstrain must be in (0, 1), none or default, got 1.5"),
        ("dstrain 0", "dstrain must be in (0, 1), none or default, got 0"),
        ("dstrain fast", "dstrain must be in (0, 1), none or default, got fast"),
    ],
)
def test_bad_values_name_the_keyword(tmp_path, extra, msg):
    wd, rc, out = _run(tmp_path, "bad", nfirst=1, nsecond=1, extra=extra)
    assert rc != 0 and msg in " ".join(error_lines(out)), out[-2000:]


def test_fix_dt_reset_is_refused(tmp_path):
    """fix dt/reset would change the step at every step behind the integrator's bookkeeping (a
    helper's trial: a warning on every step, thermo dt not the step taken, the balance wrong)."""
    deck = DECK.read_text().replace(
        "fix             step all pfsph/integrate",
        "fix             dtr all dt/reset 1 NULL 1e-5 1e-5 units box\nfix             step all pfsph/integrate",
    )
    wd = tmp_path / "dtreset"
    wd.mkdir()
    rc, out = run_lmp(deck, vars={"nfirst": 1, "nsecond": 1}, cwd=wd, timeout=60)
    errs = " ".join(error_lines(out))
    assert rc != 0 and "fix dtr (dt/reset) cannot be used with it" in errs and "dstrain" in errs, out[-2000:]


def test_displacement_baseline_refuses_the_limit(tmp_path):
    deck = DECK.read_text().replace(
        "pair_style      pfsph hratio 1.3", "pair_style      pfsph hratio 1.3 formulation disp"
    )
    wd = tmp_path / "disp"
    wd.mkdir()
    rc, out = run_lmp(deck, vars={"extra": "dstrain 0.1", "nfirst": 1, "nsecond": 1}, cwd=wd, timeout=60)
    assert rc != 0 and "dstrain needs formulation pF" in " ".join(error_lines(out)), out[-2000:]
    # left at its default the limit is off for the baseline, and the step is the cfl step
    rc, out = run_lmp(deck, vars={"nfirst": 10, "nsecond": 0}, cwd=wd, timeout=60)
    assert rc == 0 and not error_lines(out), out[-2000:]
    s = np.loadtxt(wd / "steps.dat")
    assert np.all(s[:, 2] == s[0, 2]) and np.all(s[:, 3] == 0.0)


INDENTER = """
units           si
dimension       2
boundary        s s p
atom_modify     map array
lattice         sq 1e-3 origin 0.5 0.5 0
region          blk block 0 0.024 0 0.010 -0.0005 0.0005 units box
create_box      1 blk
create_atoms    1 region blk
mass            1 $(1100*1e-6)
pair_style      pfsph
pair_coeff      * * neohookean rho 1100 E 1e6 nu 0.45
neighbor        5e-4 bin
region          bot block INF INF INF 0.001 INF INF units box
region          ind block 0.009 0.015 0.009 INF INF INF units box
group           bot region bot
group           ind region ind
fix             base bot pfsph/velocity 0 0 NULL
fix             push ind pfsph/velocity 0 -${vind} NULL
fix             step all pfsph/integrate
# (thermo on every step: the energy check runs on every step)
thermo          1
thermo_style    custom step ke pe etotal
thermo_modify   format float %.15g
run             400
"""


def _end_of(out: str) -> str:
    """How a run ended: its first ERROR line, or else its last thermo row (every digit)."""
    errs = error_lines(out)
    if errs:
        return errs[0]
    rows = [ln for ln in out.splitlines() if re.match(r"\s*400\s", ln)]
    return rows[-1].strip() if rows else ""


@pytest.mark.parametrize("vind", [12, 15])
def test_struck_block_runs_on_to_the_crush(tmp_path, vind):
    """A 24 x 10 mm rubber block (240 particles) struck at its top centre by a prescribed-velocity
    indenter: once the limit acts the largest rate swings 3-10x from step to step, and without the
    bound on the step's growth (1.25 per step) a step after a low rate strained a particle by up to
    2.2 and the run blew up at step 39 (12 m/s) or inverted a particle at step 85 (15 m/s).  With
    it no particle inverts, and the run goes on to where a particle under the indenter's edge is
    crushed (J < 0.01 at 12 m/s, step 342; it ends there with the limit's error or, with thermo on
    every step, the energy check of the same step)."""
    rc, out = run_lmp(INDENTER, vars={"vind": vind}, cwd=tmp_path, timeout=120)
    errs = " ".join(error_lines(out))
    assert "has J = det F" not in errs, errs
    if errs:
        m = re.search(r"(?:at|by) step (\d+)", errs)
        assert m and int(m.group(1)) >= 250, errs
        assert "the body is crushed or torn" in errs or "ten times |E0| + |W_ext|" in errs, errs
        if "the body is crushed or torn" in errs:  # it names the fastest particle and the most crushed
            m = re.search(r"\(J = ([-0-9.e+]+); the smallest J is ([-0-9.e+]+), particle (\d+)\)", errs)
            assert m, errs
            assert 0.0 < float(m.group(2)) <= float(m.group(1)), errs  # (15 m/s: 0.21 against 0.60)


@pytest.mark.parametrize("user_dt", [None, 3e-5])
def test_fix_defined_again_keeps_the_base_step(tmp_path, user_dt):
    """A fix pfsph/integrate defined again after a run whose steps the limit shortened: the
    shortened step left in LAMMPS's timestep is not a timestep the user gave.  The new fix takes
    the cfl step again (or, when the user gave a timestep and no cfl, that timestep), not the
    shortened step (a helper's trial: the settings line showed dt c_p/h = 0.684 after such a
    redefinition)."""
    text = DECK.read_text()
    text = text[: text.index('if "${mode} == full"')]
    if user_dt:
        text = text.replace("fix             step all", f"timestep        {user_dt}\nfix             step all")
    text += "run 12\nfix step all pfsph/integrate dstrain 0.1\nrun 5\n"
    rc, out = run_lmp(text, vars={"extra": "dstrain 0.05"}, cwd=tmp_path, timeout=60)
    assert rc == 0 and not error_lines(out), out[-3000:]
    lines = re.findall(r"pfsph/integrate: scheme verlet, dt = ([\d.e+-]+) \(dt c_p/h = ([\d.]+)", out)
    assert len(lines) == 2, lines
    shortened = re.findall(r"shortened (\d+) of 12 steps", out)
    assert shortened and int(shortened[0]) > 0, out[-3000:]
    assert lines[1] == lines[0], lines
    if user_dt:
        assert float(lines[0][0]) == pytest.approx(user_dt)
    else:
        assert lines[0][1] == "0.75"


@pytest.mark.mpi
def test_struck_block_on_two_ranks_raises_the_ghost_cutoff(tmp_path):
    """The struck block's bonds stretch past the ghost cutoff (0.0044 m) long before the crush.
    One rank does not need ghosts for them; two ranks (split across the indenter) stopped at step
    52 with "bond partner(s) missing".  The state now raises the ghost cutoff whenever the longest
    bond passes 80 % of it (seven or eight times here), and two ranks run on as one rank does: to
    the crush with kappa2 1.5, through the 400 steps with the defaults since the curvature test of
    D2 (with other particle IDs, so not to the same bits: create_atoms numbers by rank; split along
    y they are one rank's IDs, and the run is one rank's to the bit, raised cutoffs and all).  A
    restart written at step 200 keeps the raised cutoff: read on two ranks, the run ends as the
    uninterrupted run does (its error, or its last energies to every printed digit)."""
    rc, out = run_lmp(INDENTER, np=2, vars={"vind": 15}, cwd=tmp_path, timeout=200)
    whole = _end_of(out)
    raised = sum(1 for line in out.splitlines() if "the ghost cutoff is raised" in line)
    assert raised >= 3, raised  # 7 with kappa2 1.5, 8 with the default 3: the cutoff follows each stretch
    assert "bond partner" not in whole, whole
    # it runs to the end (the defaults since the curvature test of D2) or on to the crush
    m = re.search(r"at step (\d+)", whole)
    assert (rc == 0 and whole.startswith("400 ")) or (
        m and int(m.group(1)) >= 250 and "the body is crushed or torn" in whole
    ), whole
    part = INDENTER.replace("run             400", "run             200\nwrite_restart   struck.restart")
    rc, out = run_lmp(part, np=2, vars={"vind": 15}, cwd=tmp_path, timeout=200)
    assert rc == 0 and not error_lines(out), out[-2000:]
    rest = """
read_restart    struck.restart
pair_style      pfsph
pair_coeff      * * neohookean rho 1100 E 1e6 nu 0.45
neighbor        5e-4 bin
region          ind block 0.009 0.015 0.009 INF INF INF units box
group           ind region ind
fix             base bot pfsph/velocity 0 0 NULL
fix             push ind pfsph/velocity 0 -15 NULL
fix             step all pfsph/integrate
thermo          1
thermo_style    custom step ke pe etotal
thermo_modify   format float %.15g
run             200
"""
    rc, out = run_lmp(rest, np=2, cwd=tmp_path, timeout=200)
    assert _end_of(out) == whole, (_end_of(out), whole, out[-2000:])
    by_y = INDENTER.replace("region          blk block", "processors      1 * 1\nregion          blk block", 1)
    ends = []
    for np_ in (1, 2):
        rc, out = run_lmp(by_y, np=np_, vars={"vind": 15}, cwd=tmp_path, timeout=200)
        ends.append((_end_of(out), sum(1 for line in out.splitlines() if "cutoff is raised" in line)))
    assert ends[0][0] and ends[0][0] == ends[1][0] and ends[0][1] == 0 and ends[1][1] > 0, ends
