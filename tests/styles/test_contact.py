"""fix pfsph/contact (docs/fix_pfsph_contact.md): a penalty contact between particles that no
bond joins.  Two blocks that meet head-on: without the fix they pass through each other; with
it they touch and part again, the total momentum is kept to round-off (the contact forces are
equal and opposite), no particle of one comes closer than half the contact distance to one of
the other, the struck block leaves faster than the striker, and the energy balance is not
positive (the fix's work is in W_ext, its energy drop matches it)."""

import re

import numpy as np
import pytest

from _physics_helpers import DX, NEOHOOKEAN, RHO, new_lmp

from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR, LMP_TYPE_VECTOR


def _collision(dim, contact=True, scheme="verlet", skin=0.5, far=False, options="", log=None):
    """a 5^dim block at 2 m/s towards a block at rest 0.3 m away along x (skin: the neighbour
    skin in particle spacings; far: a third block at rest 40 m away, created last; options: more
    keywords of fix pfsph/integrate; log: a log file)"""
    if dim == 3:
        head = f"""dimension 3
boundary s s s
lattice sc 0.1
region box block -1 {404 if far else 14} -1 6 -1 6
region a block 0 4 0 4 0 4
region b block 8 12 0 4 0 4
region c block 396 400 0 4 0 4
"""
    else:
        head = f"""dimension 2
boundary s s p
lattice sq 0.1
region box block -1 {404 if far else 14} -1 6 -0.5 0.5
region a block 0 4 0 4 -0.5 0.5
region b block 8 12 0 4 -0.5 0.5
region c block 396 400 0 4 -0.5 0.5
"""
    lmp = new_lmp(log)
    lmp.commands_string(
        f"""units si
atom_modify map array
{head}create_box 1 box
create_atoms 1 region a
create_atoms 1 region b
{"create_atoms 1 region c" if far else ""}
group a region a
group b region b
mass 1 {RHO * DX**dim!r}
pair_style pfsph
pair_coeff * * {NEOHOOKEAN}
neighbor {skin * DX} bin
velocity a set 2.0 0 0 units box
fix step all pfsph/integrate scheme {scheme} {options}
{"fix touch all pfsph/contact" if contact else ""}
compute e all pfsph/global detectors no
variable xa equal xcm(a,x)
variable xb equal xcm(b,x)
variable va equal vcm(a,x)
variable vb equal vcm(b,x)
run 0
"""
    )
    return lmp


def _gvec(lmp, cid, n):
    return np.array([lmp.extract_compute(cid, LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)[i] for i in range(n)])


@pytest.mark.parametrize("scheme", ["verlet", "rk3"])
@pytest.mark.parametrize("dim", [2, 3])
def test_two_blocks_touch_and_part(dim, scheme):
    lmp = _collision(dim, scheme=scheme)
    try:
        P0 = _gvec(lmp, "e", 21)[3]
        dt = lmp.extract_global("dt")
        closest, touched, rises = 1.0, 0, 0.0
        steps = int(round(0.3 / dt))
        chunk = 2
        for _ in range(steps // chunk):
            lmp.command(f"run {chunk} pre no post no")
            c = lmp.extract_fix("touch", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR, 1)
            closest = min(closest, c)
            touched += lmp.extract_fix("touch", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR, 0) > 0
            rises = max(rises, _gvec(lmp, "e", 21)[18])
        e = _gvec(lmp, "e", 21)
        va, vb = lmp.extract_variable("va"), lmp.extract_variable("vb")
        assert touched >= 2, "the blocks never touched: the test would say nothing"
        assert lmp.extract_fix("touch", LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR) == 0.0  # they parted
        assert closest > 0.5, closest  # no particle went through the other block's surface
        assert abs(e[3] - P0) <= 1e-12 * abs(P0), (P0, e[3])  # equal and opposite forces
        assert vb > va and vb > 1.0 and va < 1.0, (va, vb)  # the struck block leaves faster
        assert lmp.extract_variable("xb") - lmp.extract_variable("xa") > 0.35
        # no energy created: under the leapfrog the balance never rises (its quadrature of the
        # fix's work is the kicks'), under rk3 by a few 1e-4 of E0 while the blocks touch, below
        # the integrator's warning level
        assert rises <= (1e-12 if scheme == "verlet" else 1e-3) * e[19], rises / e[19]
        assert e[18] < 0.0, e[18]
    finally:
        lmp.close()


def _state(lmp, n):
    """positions and velocities of the first n particles by ID, after 0.3 s"""
    lmp.command(f"run {int(round(0.3 / lmp.extract_global('dt')))}")
    x = np.array(lmp.gather_atoms("x", 1, 3)).reshape(-1, 3)[:n]
    v = np.array(lmp.gather_atoms("v", 1, 3)).reshape(-1, 3)[:n]
    return x, v


@pytest.mark.parametrize("dim", [2, 3])
def test_the_pairs_found_at_reneighbouring_cover_the_skin(dim):
    """The fix looks for its pairs only at LAMMPS's reneighbourings, within d + skin.  A skin of
    three spacings (a rebuild every few dozen steps while the striker closes the gap at 2 m/s)
    gives the same bits as half a spacing: a pair that came within d between two rebuilds and
    was missed would change them.  So does a third body 40 m away, which spreads the particles
    over some 10^4 bins of d + skin (the bins then widen) and touches nothing; that comparison is
    made without D2, whose cap follows the largest of the bodies' estimated frequencies: the third
    body's, the same as the struck block's but for the rounding of its positions, can be that
    largest one in its last bits (with D2 the runs then agree to round-off)."""
    n = 2 * 5**dim
    runs = {}
    for key, kw in {
        "narrow": {},
        "wide": {"skin": 3.0},
        "narrow, no D2": {"options": "kappa2 0"},
        "far, no D2": {"far": True, "options": "kappa2 0"},
        "far": {"far": True},
    }.items():
        lmp = _collision(dim, **kw)
        try:
            runs[key] = _state(lmp, n)
        finally:
            lmp.close()
    for ref, key in (("narrow", "wide"), ("narrow, no D2", "far, no D2")):
        (x0, v0), (x, v) = runs[ref], runs[key]
        # the blocks did collide (the struck block moves), so the comparison says something
        assert v0[n // 2 :, 0].mean() > 1.0, v0[n // 2 :, 0].mean()
        assert np.array_equal(x, x0) and np.array_equal(v, v0), (key, np.abs(x - x0).max(), np.abs(v - v0).max())
    # with D2: each body's frequency is estimated apart (its own power iteration), so the third
    # body moves the cap by rounding only (one power iteration over all the particles moved the
    # struck block by 8e-5 m)
    (x0, v0), (x, v) = runs["narrow"], runs["far"]
    assert np.abs(x - x0).max() < 1e-10 and np.abs(v - v0).max() < 1e-8, (np.abs(x - x0).max(), np.abs(v - v0).max())


def test_reneighbouring_that_waits_is_warned(tmp_path):
    """The fix finds its pairs when LAMMPS reneighbours.  neigh_modify settings that let a particle
    move more than skin/2 before that are a warning at set-up.  With check no the contact then
    starts late and deep inside d, and its force does more work than its energy accounts for: the
    integrator's check of the force fixes stops the run and names the neighbour settings.  The
    builds LAMMPS itself counts as dangerous (every 10 here) are a warning at the run's end, and
    once yes finds no contact at all (the blocks pass through each other).  The default (every 1
    delay 0 check yes) gives none of these."""
    settings = {
        "default": "",
        "check no": "neigh_modify every 20 delay 0 check no",
        "once": "neigh_modify once yes",
        "late": "neigh_modify every 10 delay 0 check yes",
    }
    out, err, vb = {}, {}, {}
    for key, line in settings.items():
        log = tmp_path / f"{key.replace(' ', '_')}.log"
        lmp = _collision(3, log=log)
        try:
            lmp.command(line)
            try:
                lmp.command(f"run {int(round(0.3 / lmp.extract_global('dt')))}")
            except Exception as e:
                err[key] = str(e)
            vb[key] = lmp.extract_variable("vb")
        finally:
            lmp.close()
        out[key] = log.read_text()
    assert "WARNING" not in out["default"] and "default" not in err, (err, out["default"][-2000:])
    assert "neigh_modify every 20 delay 0 check no: the fix finds its pairs when LAMMPS reneighbours" in out["check no"]
    assert re.search(
        r"force fixes touch \(pfsph/contact\) did .* more work .* a contact found late", err.get("check no", "")
    ), err
    assert "with neigh_modify once yes LAMMPS does not reneighbour during a run" in out["once"]
    assert vb["once"] == 0.0 < vb["default"], vb  # the struck block never felt the striker
    assert re.search(r"LAMMPS made \d+ dangerous neighbour builds in this run", out["late"]), out["late"][-2000:]


def test_a_group_of_one_body_is_named_in_the_log(tmp_path):
    """Both particles of a contact must be in the fix's group: with the struck block's group only,
    the log's bodies line says the group reaches one of the two bodies and that no contact between
    bodies acts, and the striker passes through (the struck block never moves)."""
    log = tmp_path / "log.lammps"
    lmp = _collision(3, contact=False, log=log)
    try:
        lmp.command("group b region b")
        lmp.command("fix touch b pfsph/contact")
        lmp.command(f"run {int(round(0.6 / lmp.extract_global('dt')))}")
        assert lmp.extract_variable("vb") == 0.0
        assert lmp.extract_variable("xa") > lmp.extract_variable("xb")
    finally:
        lmp.close()
    assert re.search(
        r"fix pfsph/contact acts between the particles of its group b only, which holds particles of 1 of the "
        r"2 bodies \(so no contact between bodies acts\)",
        log.read_text(),
    )


def test_without_the_fix_the_blocks_pass_through_each_other():
    lmp = _collision(3, contact=False)
    try:
        dt = lmp.extract_global("dt")
        lmp.command(f"run {int(round(0.6 / dt))}")
        assert lmp.extract_variable("xa") > lmp.extract_variable("xb")  # the striker came out behind
        assert lmp.extract_variable("vb") == 0.0  # and the other block never felt it
    finally:
        lmp.close()


@pytest.mark.parametrize(
    "line,message",
    [
        ("fix touch all pfsph/contact stiffness -1", r"stiffness must be a number > 0, got -1"),
        ("fix touch all pfsph/contact distance abc", r"distance must be a number > 0, got abc"),
        ("fix touch all pfsph/contact stifness 1", r"unknown keyword stifness"),
        ("fix touch all pfsph/contact distance", r"distance needs a value"),
    ],
)
def test_bad_keywords_are_errors(line, message):
    lmp = _collision(3, contact=False)
    try:
        with pytest.raises(Exception, match=message):
            lmp.command(line)
    finally:
        lmp.close()


def test_a_distance_at_the_support_is_an_error():
    lmp = _collision(3, contact=False)
    try:
        lmp.command("fix touch all pfsph/contact distance 0.3")
        with pytest.raises(Exception, match=r"distance 0.3 is not below the kernel support"):
            lmp.command("run 1")
    finally:
        lmp.close()


def test_two_contact_fixes_are_an_error():
    lmp = _collision(3)
    try:
        lmp.command("fix touch2 all pfsph/contact")
        with pytest.raises(Exception, match=r"fixes touch2? and touch2? would both act \(twice the stiffness\)"):
            lmp.command("run 1")
    finally:
        lmp.close()
