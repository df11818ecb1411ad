"""LAMMPS's force fixes inside pfsph (fix pfsph/integrate, docs/fix_pfsph_integrate.md, "Force
fixes"): every fix that adds or sets forces in post_force (addforce, gravity, setforce, walls,
springs, viscous) acts at every evaluation of every scheme, after the angular-momentum projection
of the body's own residual, so that the body's momentum changes by exactly the impulse the loads
put in, and its angular momentum by their torque impulse (the scheme's own quadrature of it)."""

from __future__ import annotations

import numpy as np
import pytest

from _physics_helpers import DX, RHO, atom_view, cp_of, make_block

SCHEMES = ["verlet", "rk2", "rk3"]
MASS = RHO * DX**3


def _block(fix, extra_before="", extra_after="", n=4):
    """A free n^3 block drifting and spinning (so that lever arms change), the loads, run 0."""
    return make_block(
        3,
        n,
        extra=extra_before + f"fix step all pfsph/integrate {fix}\n" + extra_after + "velocity all set 0.3 -0.2 0.1\n"
        "velocity all ramp vz -0.5 0.5 x 0.0 0.3 sum yes\n"
        "run 0\n",
    )


def _momenta(lmp):
    x = np.array(atom_view(lmp, "x"))
    v = np.array(atom_view(lmp, "v"))
    return MASS * v.sum(0), MASS * np.cross(x, v).sum(0)


TOP = "region top block INF INF INF INF 0.25 INF units box\ngroup top region top\n"


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("angmom", ["yes", "no"])
def test_momentum_changes_by_the_impulse_of_addforce_and_gravity(scheme, angmom):
    """p(t) - p(0) = sum F t to round-off for an off-centre addforce plus gravity, every scheme,
    with and without the projection (before: the projection cancelled them, and rk2 applied them
    at one of its two stages, half the impulse)."""
    lmp = _block(
        f"scheme {scheme} angmom {angmom}",
        extra_after=TOP + "fix push top addforce 2.0 0.0 1.0\nfix g all gravity 9.81 vector 0 -1 0\n",
    )
    p0, _ = _momenta(lmp)
    nsteps = 150
    lmp.command(f"run {nsteps}")
    dt = lmp.extract_global("dt")
    p1, _ = _momenta(lmp)
    ntop = 16
    expected = dt * nsteps * (ntop * np.array([2.0, 0.0, 1.0]) + 64 * MASS * np.array([0.0, -9.81, 0.0]))
    lmp.close()
    assert np.abs(p1 - p0 - expected).max() <= 1e-12 * np.abs(expected).max(), (p1 - p0, expected)


@pytest.mark.parametrize("scheme", ["verlet", "rk2"])
def test_angular_momentum_changes_by_the_torque_impulse_to_round_off(scheme):
    """With the projection (pF's default) the body's own forces exert no torque, so L changes by
    the torque impulse of the loads alone: for constant forces F_i both schemes integrate
    dL/dt = sum x_i x F_i by the trapezoidal rule on the step positions (docs/theory.md (48)),
    exactly.  An off-centre push along x on the top layer; the torque is written every step."""
    lmp = _block(
        f"scheme {scheme}",
        extra_after=TOP + "fix push top addforce 2.0 0.0 1.0\n"
        "variable tx equal 1.0*count(top)*xcm(top,y)\n"
        "variable ty equal 2.0*count(top)*xcm(top,z)-1.0*count(top)*xcm(top,x)\n"
        "variable tz equal -2.0*count(top)*xcm(top,y)\n",
    )
    _, L0 = _momenta(lmp)
    torques = []
    for _ in range(120):
        torques.append([lmp.extract_variable(k) for k in ("tx", "ty", "tz")])
        lmp.command("run 1 pre no post no")
    torques.append([lmp.extract_variable(k) for k in ("tx", "ty", "tz")])
    _, L1 = _momenta(lmp)
    dt = lmp.extract_global("dt")
    lmp.close()
    t = np.array(torques)
    impulse = dt * (0.5 * t[0] + t[1:-1].sum(0) + 0.5 * t[-1])
    assert np.abs(impulse).max() > 0.5
    assert np.abs(L1 - L0 - impulse).max() <= 1e-12 * np.abs(impulse).max(), (L1 - L0, impulse)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_setforce_holds_its_particles_at_every_stage(scheme):
    """fix setforce 0 0 0 on the bottom layer: their velocities never change (before: rk2's and
    rk3's first stage used the force without setforce, and the particles drifted).  Exactly
    under verlet and rk2; rk3's convex combinations 3/4 v + 1/4 v round."""
    lmp = _block(
        f"scheme {scheme}",
        extra_after="region bot block INF INF INF INF INF 0.05 units box\ngroup bot region bot\n"
        "fix hold bot setforce 0.0 0.0 0.0\n",
    )
    mask = np.array(atom_view(lmp, "x"))[:, 2] < 0.05
    v0 = np.array(atom_view(lmp, "v"))[mask]
    lmp.command("run 100")
    v1 = np.array(atom_view(lmp, "v"))[mask]
    lmp.close()
    assert mask.sum() == 16
    assert np.abs(v1 - v0).max() <= 1e-14 * np.abs(v0).max()
    if scheme != "rk3":
        assert np.array_equal(v0, v1)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_the_order_of_the_fixes_does_not_matter(scheme):
    """A force fix defined before fix pfsph/integrate acts at set-up as one defined after it
    (the integrator evaluates and projects before any fix's setup() adds its force)."""
    load = TOP + "fix push top addforce 2.0 0.0 1.0\n"
    out = []
    for before, after in ((load, ""), ("", load)):
        lmp = _block(f"scheme {scheme}", extra_before=before, extra_after=after)
        lmp.command("run 50")
        x = np.array(atom_view(lmp, "x"))
        out.append(x[np.argsort(np.array(atom_view(lmp, "id")))])
        lmp.close()
    assert np.array_equal(out[0], out[1])


def _hanging_rod(n, g=2.0):
    """A 1D rod of n particles clamped at the first (X = 0), under gravity along +x, damped by fix
    viscous (rate 10/s, near the first mode's frequency); returns X, u at rest and max |v|."""
    lmp = make_block(
        1,
        n,
        pair_opts="dim 1",
        extra="region clamp block INF 0.05 INF INF INF INF units box\ngroup clamp region clamp\n"
        "fix hold clamp pfsph/velocity 0 NULL NULL\n"
        "fix step all pfsph/integrate\n"
        f"fix g all gravity {g} vector 1 0 0\n"
        f"fix damp all viscous {10.0 * RHO * DX!r}\n"
        "run 0\n",
    )
    X0 = np.array(atom_view(lmp, "x"))[:, 0].copy()
    lmp.command("run 6000")
    u = np.array(atom_view(lmp, "x"))[:, 0] - X0
    vmax = np.abs(np.array(atom_view(lmp, "v"))[:, 0]).max()
    lmp.close()
    return X0 - X0.min(), u, vmax


def test_a_clamped_rod_under_gravity_settles_to_the_static_sag():
    """A clamped rod hanging under fix gravity, damped by fix viscous (both act at every stage),
    settles to the linear-elastic solution u(X) = g (L X - X^2 / 2) / c^2, L = (n - 1/2) dx (the
    last particle's cell ends dx/2 beyond it).  The error is the free end's, about first order in
    dx: measured max |u - u_exact| / max u_exact 7.2 % and 4.1 % at n = 11 and 21 (tip 6.7 %, 3.3 %,
    and 1.5 % at n = 41)."""
    g = 2.0
    c2 = cp_of() ** 2
    errors = []
    for n in (11, 21):
        X, u, vmax = _hanging_rod(n, g)
        L = (n - 0.5) * DX
        u_exact = g * (L * X - 0.5 * X**2) / c2
        assert vmax < 1e-9 * np.sqrt(c2) * u_exact.max() / L  # at rest
        errors.append(np.abs(u - u_exact).max() / u_exact.max())
    assert errors[1] <= 0.05, errors
    assert np.log2(errors[0] / errors[1]) >= 0.75, errors  # about first order, towards the exact sag


@pytest.mark.parametrize("scheme", SCHEMES)
def test_run_after_run_with_force_fixes_continues_bit_for_bit(scheme):
    """Two runs continue the trajectory of one, bit for bit, with force fixes: the leapfrog keeps
    the body's own force of the last step, and the fixes add theirs again at the set-up."""
    load = TOP + "fix push top addforce 2.0 0.0 1.0\nfix g all gravity 9.81 vector 0 -1 0\n"
    out = []
    for runs in (["run 60"], ["run 25", "run 35"]):
        lmp = _block(f"scheme {scheme}", extra_after=load)
        for r in runs:
            lmp.command(r)
        order = np.argsort(np.array(atom_view(lmp, "id")))
        out.append(np.hstack([np.array(atom_view(lmp, k))[order] for k in ("x", "v")]))
        lmp.close()
    assert np.array_equal(out[0], out[1])


def _bounce(tmp_path, **vars):
    """examples/bouncing at n = 4 to the apex after the first bounce; its analysis as a dict."""
    import subprocess
    import sys

    from conftest import EXAMPLES, run_lmp

    rc, out = run_lmp(EXAMPLES / "bouncing" / "in.bouncing", vars=dict(n=4, tend=0.45, **vars), cwd=tmp_path)
    assert rc == 0, out[-3000:]
    spec = subprocess.run(
        [sys.executable, str(EXAMPLES / "bouncing" / "analyse.py")], cwd=tmp_path, capture_output=True, text=True
    )
    assert spec.returncode == 0, spec.stderr
    h = np.loadtxt(tmp_path / "bounce.dat", comments="#", ndmin=2)
    row = [ln for ln in spec.stdout.splitlines() if ln.split() and ln.split()[0] == "1"]
    assert row, spec.stdout
    return h, float(row[0].split()[5])


def test_a_block_bouncing_on_a_wall_region_floor(tmp_path):
    """examples/bouncing at n = 4 (fix gravity + fix wall/region harmonic): without dissipation
    (the baseline) the total energy of block, gravity and wall is conserved over the bounce to
    0.5 % (measured 0.30 %); with the defaults the centre of mass rebounds as in the baseline
    (restitution 0.962 against 0.957), and the balance E - E0 - W_ext equals minus the energy D4
    and D2 removed to 5 % of it (measured 3.9 %: the loss is the damped ringing of the impact)."""
    from pfsph.cases import BASELINE

    hb, eb = _bounce(tmp_path / "disp", **BASELINE)
    et = hb[:, 7]
    assert abs(et[-1] / et[0] - 1.0) <= 0.005, (et[0], et[-1])
    assert hb[:, 6].max() > 0.1 * et[0]  # the wall took a good part of the energy in the contact
    hp, ep = _bounce(tmp_path / "pF")
    assert abs(ep / eb - 1.0) <= 0.01, (ep, eb)
    removed = hp[-1, 8] + hp[-1, 9]
    assert removed > 0.01 * hp[0, 7]
    assert abs(hp[-1, 11] - hp[-1, 10] + removed) <= 0.05 * removed, (hp[-1, 11], removed)


def test_a_wall_too_stiff_for_the_step_is_reported(tmp_path):
    """A fix wall/lj93 floor (epsilon 1 J, sigma 1 cm) is far stiffer than the rubber's time step
    allows: the integrator's check of the force fixes' work against the drop of their energy
    stops the run naming them, before the body inverts (before: the energy went from 1.9 J to 41 J
    and the run ended with 'J = det F <= 0 ... lower cfl' only)."""
    from conftest import EXAMPLES, run_lmp

    deck = (EXAMPLES / "bouncing" / "in.bouncing").read_text()
    deck = deck.replace(
        "fix             floor all wall/region above harmonic ${K} 0.0 $(0.5*v_dx)",
        "fix             floor all wall/lj93 zlo 0.0 1.0 0.01 0.03 units box",
    )
    assert "wall/lj93" in deck
    rc, out = run_lmp(deck, vars=dict(drop=0.005, tend=0.2), cwd=tmp_path, timeout=120)
    assert rc != 0
    errors = [ln for ln in out.splitlines() if ln.startswith("ERROR")]
    assert errors and "the force fixes gravity (gravity), floor (wall/lj93) did" in errors[0], out[-3000:]
    assert "time step is too large for their stiffness" in errors[0]
