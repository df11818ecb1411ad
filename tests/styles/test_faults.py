"""Faults that happen during a run end it with a clean, informative message:

* J = det F <= 0 (a violently compressed block; rk2 without dissipation; a timestep far above the
  stability limit) -> ERROR naming the particle ID, J and the step;
* a timestep above the stability limit -> WARNING with the limit and the largest stable step;
* a bond partner lost because the ghost cutoff is too small, on 2 ranks -> the partner-missing
  ERROR, every rank stops (no hang);
* particles dropped by a fixed ('f') boundary -> an ERROR that says so (not the ghost-cutoff advice);
* singular correction matrices (isolated particles) -> ERROR with the particle IDs, also on 2 ranks.

Never a signal, a hang or a NaN in the thermo output.
"""

from __future__ import annotations

import re

import pytest
from test_bad_settings import BASE

from conftest import run_lmp
from pfsph.io import error_lines, read_thermo

J_ERROR = re.compile(
    r"pair pfsph: particle (\d+) has J = det F = (\S+) at step (\d+) \(time (\S+)\); "
    r"(\d+) particle\(s\) are inverted or non-finite"
)


def _clean_failure(rc, out):
    assert 0 < rc < 128, f"exit status {rc} (0 = ran through, >= 128 or < 0 = a signal)\n{out[-3000:]}"
    errs = error_lines(out)
    assert errs, out[-3000:]
    rest = "\n".join(ln for ln in out.splitlines() if "MPI_Abort" not in ln)
    assert "Segmentation" not in rest and "Abort" not in rest and "signal" not in rest.lower()
    for tab in read_thermo(out):
        for name, col in tab.items():
            assert all(abs(v) < float("inf") for v in col), f"non-finite {name} printed before the error"
    return errs


def _j_error(out):
    text = "\n".join(error_lines(out))
    m = J_ERROR.search(text)
    assert m, f"no J error naming the particle, J and the step:\n{text}"
    pid, J, step = int(m.group(1)), float(m.group(2)), int(m.group(3))
    assert pid >= 1 and step >= 1
    assert J <= 0 or J != J, J  # inverted (or NaN, 'non-finite')
    return pid, J, step


def test_j_negative_compressed_block(tmp_path):
    """A 125-particle block thrown at 300 m/s against its clamped base inverts within a few steps."""
    # (with the fixed step: the deformation-rate limit would shorten the steps instead,
    # tests/parallel/test_step_limit.py)
    deck = BASE.replace("velocity        all set 0 0 -1 units box", "velocity        all set 0 0 -300 units box")
    deck = deck.replace(
        "fix             step all pfsph/integrate", "fix             step all pfsph/integrate dstrain none"
    )
    rc, out = run_lmp(deck, cwd=tmp_path, timeout=60)
    _clean_failure(rc, out)
    pid, J, step = _j_error(out)
    assert step <= 5
    assert "lower cfl, raise kappa4" in out


_SERIAL_J: list = []  # the 1-rank run's (step, inverted count), for the 2-rank run to match


@pytest.mark.parametrize("np_", [1, pytest.param(2, marks=pytest.mark.mpi)])
def test_j_negative_rk2_without_dissipation(tmp_path, np_):
    """rk2 with kappa4 = kappa2 = 0 is weakly unstable at every cfl: a warning at set-up, then the
    J error (well before the 3000 requested steps).  On 2 ranks the check's reduction overlaps a
    halo exchange: the run stops at the same step with the same number of inverted particles as on
    1 rank (the trajectory is the same bits; which of them is named depends on the ranks)."""
    deck = BASE.replace(
        "fix             step all pfsph/integrate",
        "fix             step all pfsph/integrate scheme rk2 kappa4 0 kappa2 0 cfl 0.59 dstrain none",
    )
    deck = deck.replace("run             5", "thermo          500\nrun             3000")
    rc, out = run_lmp(deck, np=np_, cwd=tmp_path, timeout=60)
    _clean_failure(rc, out)
    assert re.search(r"WARNING: .*scheme rk2 with kappa4 0 is weakly unstable at every cfl", out), out[-3000:]
    pid, J, step = _j_error(out)
    assert 5 < step < 3000
    count = int(J_ERROR.search("\n".join(error_lines(out))).group(5))
    if np_ == 1:
        _SERIAL_J[:] = [step, count]
    elif _SERIAL_J:
        assert [step, count] == _SERIAL_J


@pytest.mark.parametrize("np_", [1, pytest.param(2, marks=pytest.mark.mpi)])
def test_timestep_above_limit_is_an_error_naming_the_stable_step(tmp_path, np_):
    """`timestep 0.01` is far above the stability limit of the default scheme for this block
    (docs/theory.md (56a)-(56c)): an ERROR at set-up that names the largest stable timestep, the
    same on 1 and 2 ranks; that timestep then runs cleanly."""
    deck = BASE.replace("run             5", "timestep        0.01\nrun             50")
    rc, out = run_lmp(deck, np=np_, cwd=tmp_path, timeout=60)
    errs = _clean_failure(rc, out)
    m = re.search(
        r"timestep 0\.01 \(dt c_p / h = ([\d.]+)\) is not stable with scheme verlet .* the largest stable "
        r"timestep is ([\d.e+-]+) \(cfl ([\d.]+)\)",
        "\n".join(errs),
    )
    assert m, out[-3000:]
    courant, dtmax, cflmax = (float(g) for g in m.groups())
    assert courant > 2.0 and 0.5 < cflmax < 1.2
    assert dtmax == pytest.approx(0.01 * cflmax / courant, rel=2e-3)
    # the named step (rounded down a little) is stable: 400 steps, no error, J stays near 1
    deck = BASE.replace(
        "run             5", f"timestep        {0.99 * dtmax:.6g}\nthermo          100\nrun             400"
    )
    rc, out = run_lmp(deck, np=np_, cwd=tmp_path / "ok", timeout=120)
    assert rc == 0 and not error_lines(out), out[-3000:]
    minj = read_thermo(out)[-1]["c_e[10]"]
    assert minj.min() > 0.9


def test_timestep_below_limit_is_used_without_warning(tmp_path):
    """The counterpart: a timestep given before the first run and below the limit is used silently."""
    deck = BASE.replace(
        "run             5", "timestep        0.001\nthermo_style    custom step dt c_e[10]\nrun             5"
    )
    rc, out = run_lmp(deck, cwd=tmp_path, timeout=60)
    assert rc == 0 and not error_lines(out), out[-3000:]
    assert "above the stability limit" not in out
    assert read_thermo(out)[-1]["Dt"][-1] == 0.001


PULL = """\
units           si
dimension       3
boundary        s s s
atom_modify     map array
processors      * 1 1
lattice         sc 0.1
region          body block 0 0.8 0 0.4 0 0.4 units box
create_box      1 body
create_atoms    1 region body
mass            1 1.0
pair_style      pfsph hratio 1.3 stretch 1
pair_coeff      * * neohookean rho 1000 E 1e6 nu 0.3
neighbor        0.02 bin
region          l block INF 0.05 INF INF INF INF units box
region          r block 0.75 INF INF INF INF INF units box
group           l region l
group           r region r
fix             a l pfsph/velocity -200 0 0
fix             b r pfsph/velocity 200 0 0
fix             step all pfsph/integrate cfl 0.3
compute         e all pfsph/global
thermo_style    custom step c_e[3] c_e[10]
thermo          1
run             200
"""


@pytest.mark.mpi
@pytest.mark.parametrize("np_", [2, 3])
def test_partner_missing_on_several_ranks(tmp_path, np_):
    """A block pulled apart at 2 x 200 m/s with the smallest ghost cutoff (`stretch 1`) on 2 or 3
    ranks split along x, reneighboured only every 50 steps: the ghost cutoff, which grows with the
    longest bond at each reneighbouring, cannot follow the bonds across the sub-domain boundary
    (with LAMMPS's default reneighbouring the same pull runs through on 2 ranks, raising the
    cutoff six times).  The run must stop on every rank with the partner-missing ERROR (naming
    the step, both particles and the cutoff), within the timeout."""
    deck = PULL.replace(
        "neighbor        0.02 bin", "neighbor        0.02 bin\nneigh_modify    every 50 delay 0 check no"
    )
    rc, out = run_lmp(deck, np=np_, cwd=tmp_path, timeout=60)
    errs = _clean_failure(rc, out)
    assert f"{np_} by 1 by 1 MPI processor grid" in out
    text = "\n".join(errs)
    m = re.search(
        r"pfsph: (\d+) bond partner\(s\) missing at step (\d+): particle (\d+) lost its partner "
        r"(\d+)\. The partner is farther away than the ghost cutoff \(([\d.]+)\)",
        text,
    )
    assert m, text
    assert int(m.group(1)) >= 1 and int(m.group(3)) != int(m.group(4))
    assert float(m.group(5)) >= 2 * 1.3 * 0.1 * 1.0 + 0.02 - 1e-12  # (raised at the set-up)
    assert "comm_modify cutoff" in text and "stretch" in text and "reneighbour more often" in text
    # the run stopped at the step named in the error (no step after it was printed)
    step = int(m.group(2))
    th = read_thermo(out)
    assert not th or th[-1]["Step"].size == 0 or th[-1]["Step"][-1] <= step


@pytest.mark.mpi
def test_partner_missing_is_cured_by_stretch(tmp_path):
    """The advice of the message works: the same pull for a few steps with `stretch 3` on 2 ranks
    has all partners (the run then stops with the J error of the violent pull, or ends)."""
    deck = PULL.replace("stretch 1", "stretch 3").replace("run             200", "run             3")
    rc, out = run_lmp(deck, np=2, cwd=tmp_path, timeout=60)
    assert "bond partner(s) missing" not in out, out[-3000:]
    assert rc == 0 and not error_lines(out), out[-3000:]


LEAVES_BOX = (
    BASE.replace("boundary        s s s", "boundary        f f f")
    .replace(
        "create_box      1 body",
        "region          box block -0.05 0.55 -0.05 0.45 -0.05 0.45 units box\ncreate_box      1 box",
    )
    .replace("pair_style      pfsph hratio 1.3", "pair_style      pfsph hratio 1.3 stretch 3")
    .replace(
        "region          base block INF 0.05 INF INF INF INF units box\ngroup           base region base\n"
        "velocity        all set 0 0 -1 units box\nfix             clamp base pfsph/velocity 0 0 0",
        "region          r block 0.35 INF INF INF INF INF units box\ngroup           r region r\n"
        "fix             out r pfsph/velocity 50 0 0",
    )
    .replace("run             5", "thermo          1\nrun             200")
)


@pytest.mark.parametrize("np_", [1, pytest.param(2, marks=pytest.mark.mpi)])
def test_particles_leaving_a_fixed_box_are_named_as_the_cause(tmp_path, np_):
    """A face of the block pulled at 50 m/s through the x face of a fixed ('f') box 0.15 m away:
    LAMMPS drops the particles that cross it.  The error must say that particles left the box (how
    many, at which step, through which face) and point to 's'/'m' boundaries, not to the ghost
    cutoff (whose advice would not help: `stretch 3` is ample here)."""
    assert "pfsph/velocity 50 0 0" in LEAVES_BOX and "f f f" in LEAVES_BOX
    rc, out = run_lmp(LEAVES_BOX, np=np_, cwd=tmp_path, timeout=60)
    text = "\n".join(_clean_failure(rc, out))
    m = re.search(r"pfsph: (\d+) particle\(s\) left the simulation box by step (\d+)", text)
    assert m, text
    # the 5 x 5 face at X = 0.4 (and no more) has crossed X = 0.55 when the error stops the run
    assert int(m.group(1)) == 25 and int(m.group(2)) >= 1, text
    assert "boundary 'f'" in text and "'s' or 'm'" in text
    assert "ghost cutoff" not in text
    # and the face they crossed: the upper x face at 0.55 (not the nearer y and z faces at -0.05)
    assert "which crossed the upper x face of the box (x = 0.55)" in text, text


ISOLATED = (
    BASE.replace("boundary        s s s", "boundary        f f f")
    .replace("create_box      1 body", "region          big block 0 0.4 0 0.4 0 3.0 units box\ncreate_box      1 big")
    .replace(
        "create_atoms    1 region body",
        "create_atoms    1 region body\n"
        "create_atoms    1 single 0.2 0.2 2.5 units box\ncreate_atoms    1 single 0.2 0.2 2.0 units box",
    )
)


@pytest.mark.parametrize("np_", [1, pytest.param(2, marks=pytest.mark.mpi)])
def test_singular_correction_names_the_particles(tmp_path, np_):
    """Two particles far from the block (no partner inside 2h): the run stops at the bond build with
    the singular-matrix ERROR listing exactly their IDs (81 and 82), on 1 and 2 ranks."""
    rc, out = run_lmp(ISOLATED, np=np_, cwd=tmp_path, timeout=60)
    errs = _clean_failure(rc, out)
    text = "\n".join(errs)
    m = re.search(
        r"kernel-correction matrix is singular or ill-conditioned .* at (\d+) particle\(s\), IDs: ([\d ]+)", text
    )
    assert m, text
    assert int(m.group(1)) == 2
    assert sorted(int(t) for t in m.group(2).split()) == [81, 82]
    assert "increase hratio" in text
