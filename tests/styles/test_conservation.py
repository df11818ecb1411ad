"""Conservation properties of the time-discrete schemes on small free bodies
(docs/theory.md (20)-(21), (54)-(55), (25); docs/theory.md (27), (32), (49)).

* `formulation pF` with kappa4 0 and kappa2 0 (and no projection) is the displacement scheme `formulation disp` (§C3): the same
  trajectory and the same F to round-off under rk2, rk3 and verlet;
* energy: the semi-discrete energy is conserved exactly without JST, so under `scheme rk3`
  the total-energy drift over a fixed physical time is the time-integration error, O(dt^3);
* with the default dissipation the total energy never increases under rk2 and rk3; under the
  leapfrog (`scheme verlet`, the default) the conserved quantity is the shadow energy with the
  kinetic part 1/2 m v^{n+1/2} . v^{n-1/2} (docs/theory.md (27a)): exactly conserved for a linear
  material without dissipation, and it does not grow with the defaults;
* linear momentum is conserved to round-off by every scheme; under `formulation disp` with
  leapfrog (`scheme verlet`) angular momentum is conserved to round-off as well.
"""

import numpy as np
import pytest

from _physics_helpers import DX, LINEAR, NEOHOOKEAN, RHO, F_view, atom_view, global_vector, make_block, order_by_tag

from lammps import LMP_STYLE_ATOM, LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR

# (model dimension, particles per edge): a 6^3 block, a 10^2 plane-strain block, a 20-particle rod
BODIES = [(3, 6), (2, 10), (1, 20)]


def _free_body(dim, n, fix, pair_opts="", material=NEOHOOKEAN):
    return make_block(
        dim,
        n,
        material=material,
        pair_opts=pair_opts,
        extra=f"fix step all pfsph/integrate {fix}\n"
        "compute e all pfsph/global\n"
        "thermo_style custom step c_e[1] c_e[2] c_e[3]\n"
        "run 0\n",
    )


def _set_velocity(lmp, dim, n, kind, amp=2.0, omega=20.0):
    X = np.array(atom_view(lmp, "x"))
    L = (n - 1) * DX
    Y = X / L
    c = np.cos
    pi = np.pi
    vib = np.stack(
        [c(pi * Y[:, 0]) + c(pi * Y[:, 1]), c(pi * Y[:, 2]) - 0.5 * c(pi * Y[:, 0]), c(pi * Y[:, 0]) * c(pi * Y[:, 1])],
        axis=1,
    )
    if dim == 1:
        vib = np.stack([c(pi * Y[:, 0]) + 0.5 * c(2 * pi * Y[:, 0]), 0 * Y[:, 0], 0 * Y[:, 0]], axis=1)
    if dim == 2:
        vib = np.stack(
            [c(pi * Y[:, 0]) + c(pi * Y[:, 1]), c(pi * Y[:, 0]) * c(pi * Y[:, 1]) - 0.5 * c(pi * Y[:, 0]), 0 * Y[:, 0]],
            axis=1,
        )
    w = np.array([0.3, -0.5, 1.0]) * omega if dim == 3 else np.array([0.0, 0.0, omega])
    spin = np.cross(w, X - 0.5 * L) + np.array([1.0, -2.0, 0.5])
    if dim == 1:
        spin = np.tile([1.0, 0.0, 0.0], (len(X), 1))  # no rotation of a 1D rod: translation
    if kind == "vibrate":
        vel = amp * vib
    elif kind == "spin":
        vel = spin
    elif kind == "spin+vibrate":
        vel = spin + amp * vib
    else:
        raise ValueError(kind)
    vel[:, dim:] = 0.0
    v = atom_view(lmp, "v")
    v[:, :] = vel
    lmp.command("run 0")


def _energy_history(lmp, nsteps, every=1):
    """total energy c_e[3] at step 0, every, 2 every, ... nsteps of the next run"""
    lmp.command(f"fix ev all vector {every} c_e[3]")
    lmp.command(f"run {nsteps}")
    hist = np.array([lmp.extract_fix("ev", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR, i) for i in range(nsteps // every + 1)])
    lmp.command("unfix ev")
    return hist


# ---------------------------------------------------------------- pF == disp without JST


def _trajectory(formulation, scheme, dim, n, nsteps, corr):
    # the regression identity of §C3 holds for p-F without JST and without the projection
    lmp = _free_body(
        dim,
        n,
        f"scheme {scheme} cfl 0.3 kappa4 0 kappa2 0 angmom no",
        pair_opts=f"formulation {formulation} correction {corr}",
    )
    try:
        _set_velocity(lmp, dim, n, "spin+vibrate")
        lmp.command(f"run {nsteps}")
        o = order_by_tag(lmp)
        return (
            np.array(atom_view(lmp, "x"))[o],
            np.array(atom_view(lmp, "v"))[o],
            np.array(F_view(lmp))[o],
            global_vector(lmp, "e", 10),
        )
    finally:
        lmp.close()


@pytest.mark.parametrize("corr", ["mixed", "gradient"])
@pytest.mark.parametrize("scheme", ["rk2", "verlet", "rk3"])
@pytest.mark.parametrize("dim,n", BODIES)
def test_pF_without_jst_equals_disp(dim, n, scheme, corr):
    nsteps = 150
    xa, va, Fa, ea = _trajectory("pF", scheme, dim, n, nsteps, corr)
    xb, vb, Fb, eb = _trajectory("disp", scheme, dim, n, nsteps, corr)
    L = (n - 1) * DX
    # the body moved and deformed substantially, so the comparison is not trivial
    assert ea[9] < 0.995
    assert np.abs(Fa - np.eye(3).ravel()).max() > 0.02
    ex = np.abs(xa - xb).max() / L
    ev = np.abs(va - vb).max() / np.abs(va).max()
    eF = np.abs(Fa - Fb).max() / np.abs(Fa).max()
    eE = abs(ea[2] - eb[2]) / abs(ea[2])
    assert max(ex, ev, eF, eE) <= 1e-9, (
        f"pF (kappa4 0) differs from disp under {scheme}: x {ex:.2e}, v {ev:.2e}, F {eF:.2e}, E {eE:.2e}"
    )


# ---------------------------------------------------------------- energy


def _rk3_drift(dim, n, cfl, nsteps, material):
    # undamped: no JST and no projection (the projection does work on a spinning body)
    lmp = _free_body(dim, n, f"scheme rk3 kappa4 0 kappa2 0 angmom no cfl {cfl}", material=material)
    try:
        _set_velocity(lmp, dim, n, "vibrate")
        e0 = global_vector(lmp, "e", 10)
        lmp.command(f"run {nsteps}")
        e1 = global_vector(lmp, "e", 10)
        t = lmp.extract_global("dt") * nsteps
        return e1[2] - e0[2], e0[2], t
    finally:
        lmp.close()


@pytest.mark.parametrize("material", ["neohookean", "linear"])
@pytest.mark.parametrize("dim,n", BODIES)
def test_rk3_energy_drift_is_third_order(dim, n, material):
    mat = NEOHOOKEAN if material == "neohookean" else LINEAR
    cfls = [0.4, 0.2, 0.1, 0.05]
    n0 = 40  # steps at cfl 0.4: about two periods of the block's fundamental mode
    runs = [_rk3_drift(dim, n, c, n0 * round(0.4 / c), mat) for c in cfls]
    drift = np.array([r[0] for r in runs])
    E0 = runs[0][1]
    times = np.array([r[2] for r in runs])
    assert np.allclose(times, times[0], rtol=1e-12)
    # SSP-RK3 on the undamped (purely oscillatory) semi-discrete system only loses energy
    assert np.all(drift < 0.0), drift
    assert abs(drift[0]) > 1e-4 * E0  # measurable at the coarsest step
    order = np.polyfit(np.log(cfls[:3]), np.log(np.abs(drift[:3])), 1)[0]
    assert 2.5 <= order <= 3.5, f"energy drift order {order:.3f} (drifts {drift / E0})"
    # and asymptotically: the last halving gives 3 closely
    last = np.log2(drift[2] / drift[3])
    assert 2.9 <= last <= 3.1, f"energy drift order {last:.3f} between cfl 0.1 and 0.05"


def _balance_history(lmp, nsteps):
    """per step of the next run: total energy E (c_e[3]) and the balance E (+ shadow) - E0 - W_ext
    (c_e[19]), the D4 and D2 energy removed and the projection work (c_e[16], c_e[17], c_e[18])"""
    lmp.command("fix ev all vector 1 c_e[3] c_e[19] c_e[16] c_e[17] c_e[18]")
    lmp.command(f"run {nsteps}")
    hist = np.array([[lmp.extract_fix("ev", LMP_STYLE_GLOBAL, 2, i, j) for j in range(5)] for i in range(nsteps + 1)])
    lmp.command("unfix ev")
    return hist


@pytest.mark.parametrize("kind", ["vibrate", "spin+vibrate"])
@pytest.mark.parametrize("dim,n", [(3, 6), (2, 10), (1, 50)])
def test_leapfrog_shadow_energy_is_exact_for_a_linear_material(dim, n, kind):
    """docs/theory.md (27a): for a linear material without dissipation the leapfrog conserves
    1/2 v^{n+1/2} . M v^{n-1/2} + 1/2 x^n . K x^n exactly, so the balance c_e[19] (which adds the
    shadow correction to E) stays at round-off while E itself oscillates.  The velocities are set
    between runs (after 'run 0' at rest): the balance counts that as external work."""
    lmp = _free_body(dim, n, "scheme verlet kappa4 0 kappa2 0 angmom no", material=LINEAR)
    try:
        _set_velocity(lmp, dim, n, kind)
        e0 = global_vector(lmp, "e", 19)
        assert e0[14] == pytest.approx(e0[2], rel=1e-12)  # W_ext = the kinetic energy put in
        hist = _balance_history(lmp, 300)
        E, bal = hist[:, 0], hist[:, 1]
        assert np.ptp(E) > 1e-4 * E[0]  # the plain energy oscillates measurably
        assert np.abs(bal).max() <= 1e-12 * E[0], f"shadow balance drifted by {np.abs(bal).max() / E[0]:.2e}"
    finally:
        lmp.close()


# rk2 at its former defaults (kappa4 1/8, cfl 0.3), rk3 and verlet at theirs
SCHEMES = {"rk2": "scheme rk2 cfl 0.3 kappa4 0.125", "rk3": "scheme rk3", "verlet": "scheme verlet"}


@pytest.mark.parametrize("kind", ["vibrate", "spin+vibrate"])
@pytest.mark.parametrize("material", ["neohookean", "linear"])
@pytest.mark.parametrize("dim,n", [(3, 6), (2, 10), (1, 50)])
@pytest.mark.parametrize("d2", ["kappa2 0", ""], ids=["D4", "defaults"])
@pytest.mark.parametrize("scheme", ["rk2", "rk3", "verlet"])
def test_default_settings_energy_never_increases(scheme, dim, n, material, kind, d2):
    """docs/theory.md (27), (32), (49): with the dissipation on, energy is only removed.  Under rk2
    and rk3 the total energy never increases from one step to the next (to round-off with D4
    alone; the default D2 acts on the velocity less its local rigid rotation, which is not
    provably dissipative, so there 1e-7 of the energy per step).  Under the leapfrog the energy
    oscillates by O(dt^2) (docs/theory.md (27a)); its shadow energy E0 + c_e[19] never rises
    above its start by more than that oscillation, and ends below it."""
    mat = NEOHOOKEAN if material == "neohookean" else LINEAR
    lmp = _free_body(dim, n, f"{SCHEMES[scheme]} {d2}", material=mat)
    try:
        _set_velocity(lmp, dim, n, kind)
        hist = _balance_history(lmp, 300)
        E = hist[:, 0]
        if scheme == "verlet":
            shadow = E[0] + hist[:, 1] - hist[0, 1]
            rise = (shadow - shadow[0]).max()
            assert rise <= 2e-3 * E[0], f"shadow energy rose by {rise / E[0]:.3e} of E0"
            assert shadow[-1] < shadow[0]
        else:
            tol = 1e-13 if d2 else 1e-7
            inc = np.diff(E)
            worst = int(np.argmax(inc))
            assert inc.max() <= tol * E[0], (
                f"total energy rose by {inc.max():.3e} (relative {inc.max() / E[0]:.3e}) at step {worst + 1}"
            )
        assert E[-1] < E[0]
    finally:
        lmp.close()


def _balance_residual(dim, n, fix, nsteps):
    """(E - E0 - W_ext) + removed - projection work after nsteps, and the energy removed"""
    lmp = _free_body(dim, n, fix)
    try:
        _set_velocity(lmp, dim, n, "spin+vibrate")
        hist = _balance_history(lmp, nsteps)
        bal, d4, d2, proj = hist[-1, 1:]
        assert d4 + d2 > 0.02 * hist[0, 0] and bal < 0.0
        return bal + d4 + d2 - proj, d4 + d2
    finally:
        lmp.close()


@pytest.mark.parametrize("scheme", ["rk2", "verlet"])
@pytest.mark.parametrize("dim,n", [(3, 6), (2, 10)])
def test_energy_balance_closes(scheme, dim, n):
    """docs/theory.md (27): E - E0 - W_ext (c_e[19]) is the energy the run removed; the D4 and D2
    columns and the projection work account for it to within the time-integration error of the
    power quadrature (under 1 per cent for rk2 and 4 per cent for the leapfrog on these coarse,
    strongly damped blocks, 300 steps)."""
    resid, removed = _balance_residual(dim, n, SCHEMES[scheme], 300)
    assert abs(resid) <= 0.05 * removed, (resid, removed)


@pytest.mark.parametrize("dim,n", [(3, 6), (2, 10)])
def test_rk3_removes_energy_of_its_own_at_third_order(dim, n):
    """SSP-RK3 damps the fast modes by itself (|G(iy)|^2 = 1 - y^4/12 + y^6/36): the part of the
    balance the D4 and D2 columns do not explain is negative and shrinks as dt^3 (a factor near
    8 per halving of cfl over the same time)."""
    res = [_balance_residual(dim, n, f"scheme rk3 cfl {c}", k)[0] for c, k in [(0.5, 300), (0.25, 600), (0.125, 1200)]]
    assert all(r < 0.0 for r in res), res
    ratios = [res[0] / res[1], res[1] / res[2]]
    assert all(5.0 < q < 11.0 for q in ratios), ratios


@pytest.mark.parametrize("dim,n", [(3, 6), (2, 10)])
def test_rk2_without_dissipation_gains_energy(dim, n):
    """docs/theory.md (54)-(55): TVD-RK2 amplifies an undamped (purely oscillatory) system, so with
    kappa4 0 the energy grows (a warning says so at set-up; this is why rk2 needs kappa4), until
    the run stops with an ERROR: the energy balance (on thermo steps, once a quarter of the
    energy is created, or once the energy is ten times its scale: the deformation-rate limit
    shortens the steps of the growing run) or the inverted-particle check, whichever comes first."""
    lmp = _free_body(dim, n, "scheme rk2 cfl 0.3 kappa4 0 kappa2 0")
    try:
        _set_velocity(lmp, dim, n, "vibrate")
        hist = _energy_history(lmp, 60, every=1)
        assert hist[-1] > 1.005 * hist[0]
        assert np.diff(hist).min() > -1e-12 * hist[0]  # every step gains
        with pytest.raises(Exception, match=r"energy grew (by|to) .* unstable|has J = det F = -"):
            lmp.command("run 3000")
    finally:
        lmp.close()


@pytest.mark.parametrize("corr", ["mixed", "gradient"])
@pytest.mark.parametrize("dim,n", [(3, 6), (2, 10)])
def test_disp_verlet_conserves_linear_and_angular_momentum(dim, n, corr):
    lmp = _free_body(dim, n, "scheme verlet", pair_opts=f"formulation disp correction {corr}")
    try:
        _set_velocity(lmp, dim, n, "spin+vibrate")
        e0 = global_vector(lmp, "e", 10)
        lmp.command("run 200")
        e1 = global_vector(lmp, "e", 10)
        assert e1[9] < 0.995  # the body did deform
        P0, P1 = e0[3:6], e1[3:6]
        A0, A1 = e0[6:9], e1[6:9]
        dP = np.abs(P1 - P0).max() / np.abs(P0).max()
        dA = np.abs(A1 - A0).max() / np.abs(A0).max()
        assert dP <= 1e-13, f"linear momentum drift {dP:.3e}"
        assert dA <= 1e-13, f"angular momentum drift {dA:.3e}"
    finally:
        lmp.close()


@pytest.mark.parametrize("formulation,scheme", [("pF", "rk2"), ("pF", "rk3"), ("disp", "rk2"), ("disp", "rk3")])
@pytest.mark.parametrize("dim,n", BODIES)
def test_linear_momentum_conserved_every_scheme(dim, n, formulation, scheme):
    # disp under rk2 is weakly unstable (no D4): a small cfl keeps the growth small over the run
    fix = f"scheme {scheme}" + (" kappa4 0.05" if formulation == "pF" else " cfl 0.1" if scheme == "rk2" else "")
    lmp = _free_body(dim, n, fix, pair_opts=f"formulation {formulation}")
    try:
        _set_velocity(lmp, dim, n, "spin+vibrate")
        e0 = global_vector(lmp, "e", 10)
        lmp.command("run 200")
        e1 = global_vector(lmp, "e", 10)
        dP = np.abs(e1[3:6] - e0[3:6]).max() / np.abs(e0[3:6]).max()
        assert dP <= 1e-13, f"linear momentum drift {dP:.3e}"
    finally:
        lmp.close()


@pytest.mark.parametrize("scheme", ["verlet", "rk2", "rk3"])
@pytest.mark.parametrize("dim,n", [(3, 6), (2, 10)])
def test_default_settings_conserve_angular_momentum_with_projection(dim, n, scheme):
    """docs/theory.md (27), (32), (49): 'angular momentum to round-off with the projection (spinning cube)'
    (the lever arms of (48), and for rk3 the end-of-step lever arm and torque target of its last
    stage, (49b), which before left a third-order drift: 1.1e-3 at cfl 0.3; pF with JST drifts by
    1e-3 without the projection)"""
    lmp = _free_body(dim, n, f"scheme {scheme}")
    try:
        _set_velocity(lmp, dim, n, "spin+vibrate")
        e0 = global_vector(lmp, "e", 10)
        lmp.command("run 200")
        e1 = global_vector(lmp, "e", 10)
        dA = np.abs(e1[6:9] - e0[6:9]).max() / np.abs(e0[6:9]).max()
        assert dA <= 1e-12, f"angular momentum drift {dA:.3e}"
    finally:
        lmp.close()


@pytest.mark.parametrize("scheme", ["verlet", "rk2"])
def test_run_after_run_continues_the_trajectory_bit_for_bit(scheme):
    """Two runs of 40 steps give exactly the state of one run of 80 steps. The leapfrog's force of
    the last step depends on the half-step velocity (D4, D2, the F drift), so the integrator keeps
    it across runs instead of re-evaluating it at the set-up; rk2's is a function of the state."""
    finals = []
    for split in (False, True):
        lmp = _free_body(3, 6, f"scheme {scheme} kappa2 1 sensor_form peak")
        _set_velocity(lmp, 3, 6, "spin+vibrate")
        if split:
            lmp.command("run 40")
            lmp.command("run 40")
        else:
            lmp.command("run 80")
        o = order_by_tag(lmp)
        finals.append((np.array(atom_view(lmp, "x"))[o], np.array(atom_view(lmp, "v"))[o], np.array(F_view(lmp))[o]))
        lmp.close()
    for a, b in zip(finals[0], finals[1]):
        assert np.array_equal(a, b), np.abs(np.asarray(a) - np.asarray(b)).max()


def test_velocity_between_runs_is_not_undone_by_the_kept_force():
    """The leapfrog keeps its last force across runs only while the state is unchanged: after a
    change of v between runs it re-evaluates the force (the kept one belongs to the old
    velocities), and W_ext counts the energy put in."""
    lmp = _free_body(3, 6, "")
    _set_velocity(lmp, 3, 6, "vibrate")
    lmp.command("run 20")
    o = order_by_tag(lmp)
    f_end = np.array(atom_view(lmp, "f"))[o]
    lmp.command("run 0")
    assert np.array_equal(np.array(atom_view(lmp, "f"))[o], f_end)  # unchanged state: kept
    before = global_vector(lmp, "e", 19)
    v = atom_view(lmp, "v")
    v[:, :] *= 2.0
    lmp.command("run 0")
    assert not np.allclose(np.array(atom_view(lmp, "f"))[o], f_end, rtol=1e-6, atol=0.0)  # re-evaluated
    c = global_vector(lmp, "e", 19)
    # the kinetic energy quadrupled; the leapfrog's shadow term of the re-evaluated force differs
    # from that of the kept one by O(dt^2) of E
    assert c[14] - before[14] == pytest.approx(3.0 * before[0], rel=1e-3)
    lmp.close()


def test_a_changed_state_between_runs_is_logged(tmp_path):
    """When the leapfrog cannot take its kept force back (something moved x, v or F between the
    runs: here displace_atoms by 1e-12 m, as LAMMPS's shift balancer moves positions by an ulp),
    the log says that the run does not continue the previous one bit for bit; a plain run after
    run says nothing."""
    from test_bad_settings import BASE

    from conftest import run_lmp

    deck = BASE.replace("run             5", "run 5\nrun 5\ndisplace_atoms all move 1e-12 0 0 units box\nrun 5\nrun 5")
    assert deck.count("run 5") == 4
    rc, out = run_lmp(deck, cwd=tmp_path, timeout=60)
    assert rc == 0, out[-3000:]
    msg = "pfsph/integrate: x, v or F changed since the last run"
    assert out.count(msg) == 1, out[-3000:]
    # at the set-up of the third run: after two runs' Loop time lines, before the third's
    assert out[: out.index(msg)].count("Loop time") == 2, out[-3000:]


@pytest.mark.parametrize("scheme", ["verlet", "rk2", "rk3"])
@pytest.mark.parametrize("angmom", ["no", "yes"])
def test_the_work_of_lammps_force_fixes_is_external_work(scheme, angmom):
    """docs/theory.md (27a): a LAMMPS force fix (fix addforce) does work on the body at every stage;
    W_ext = c_e[15] counts it with the stages' weights, so the balance E - E0 - W_ext (c_e[19]) is
    the numerical dissipation (c_e[16] + c_e[17]) plus the projection's work (c_e[18]), whichever
    scheme applies the force and whether or not the projection runs (it projects the body's own
    residual before the fix adds its force)."""
    lmp = _free_body(3, 6, f"scheme {scheme} angmom {angmom}")
    _set_velocity(lmp, 3, 6, "vibrate", amp=0.5)
    lmp.command("fix push all addforce 0.0 0.0 20.0")
    lmp.command("run 200")
    c = global_vector(lmp, "e", 19)
    lmp.close()
    E, wext, proj, bal = c[2], c[14], c[17], c[18]
    assert wext > 0.5 * E  # the push did most of the work
    removed = c[15] + c[16]
    # uncounted, the push's work would be the whole of W_ext; counted, what is left is the
    # quadrature error of the work integrals (measured: 1.5e-4, 1.7e-4, 2.9e-4 of W_ext under
    # verlet, rk2, rk3, with or without the projection)
    assert abs(bal - (proj - removed)) <= 1e-3 * abs(wext), (bal, proj, removed, wext)
    assert abs(proj) <= 1e-2 * removed  # the push is not projected away


def test_leapfrog_shadow_energy_is_exact_for_a_clamped_linear_block():
    """The shadow term leaves out the prescribed components (they are not kicked): a clamped,
    undamped linear block keeps c_e[19] at round-off too (with them it swung by 1 % of E0)."""
    lmp = make_block(
        3,
        6,
        material=LINEAR,
        extra="region base block INF INF INF INF INF 0.05 units box\n"
        "group base region base\n"
        "fix clamp base pfsph/velocity 0 0 0\n"
        "fix step all pfsph/integrate scheme verlet kappa4 0 kappa2 0 angmom no\n"
        "compute e all pfsph/global\n"
        "thermo_style custom step c_e[1] c_e[2] c_e[3]\n"
        "run 0\n",
    )
    try:
        _set_velocity(lmp, 3, 6, "vibrate")
        hist = _balance_history(lmp, 300)
        E, bal = hist[:, 0], hist[:, 1]
        assert np.ptp(E) > 1e-4 * E[0]
        assert np.abs(bal).max() <= 1e-12 * E[0], f"shadow balance drifted by {np.abs(bal).max() / E[0]:.2e}"
    finally:
        lmp.close()


def _driven_block(scheme, cfl, extra):
    """A linear block clamped at its base, its top layer driven sideways at v = sin(300 t) by
    fix pfsph/velocity, without D4, D2 or the projection; extra goes before the set-up run."""
    return make_block(
        3,
        6,
        material=LINEAR,
        extra="region base block INF INF INF INF INF 0.05 units box\n"
        "region top block INF INF INF INF 0.45 INF units box\n"
        "group base region base\n"
        "group top region top\n"
        "variable vd equal sin(300*time)\n"
        "fix clamp base pfsph/velocity 0 0 0\n"
        "fix drive top pfsph/velocity v_vd NULL NULL\n"
        f"fix step all pfsph/integrate scheme {scheme} cfl {cfl} kappa4 0 kappa2 0 angmom no\n" + extra + "run 0\n",
    )


@pytest.mark.parametrize("scheme", ["verlet", "rk2", "rk3"])
def test_a_time_dependent_prescribed_velocity_is_followed_to_second_order(scheme):
    """fix pfsph/velocity with v_name: the driven layer's displacement follows the integral of the
    prescribed velocity, (1 - cos wt)/w, to second order in dt (the leapfrog's half-step velocity
    of a prescribed component is its value at t^(n+1/2); rk3's stages take the values at their
    stage times t^n + dt, t^n + dt/2, t^n + dt; before, both took the value at t^(n+1), first
    order)."""
    errs = []
    for cfl in (0.6, 0.3):
        lmp = _driven_block(scheme, cfl, "variable xt equal xcm(top,x)\n")
        try:
            dt = lmp.extract_global("dt")
            steps = int(round(0.01 / dt))
            x0 = lmp.extract_variable("xt")
            lmp.command(f"run {steps}")
            t = steps * dt
            u = lmp.extract_variable("xt") - x0
            errs.append(abs(u - (1.0 - np.cos(300.0 * t)) / 300.0))
        finally:
            lmp.close()
    assert errs[0] < 0.05 * (2.0 / 300.0), errs  # the peak displacement is 2/w
    assert errs[1] < 0.28 * errs[0], errs  # second order: a quarter per halving (first order: a half)


@pytest.mark.parametrize("scheme", ["verlet", "rk2", "rk3"])
def test_the_work_of_a_driven_layer_closes_the_balance_to_second_order(scheme):
    """A layer driven by fix pfsph/velocity (v = sin(300 t), no D4 or D2) does work on a linear
    block; E - E0 - W_ext (c_e[19]) is the time-integration error of the scheme.  rk2 and rk3:
    it shrinks at least as dt^2.  The leapfrog takes the reaction's work as
    v^(n+1/2) . (f^n + f^(n+1))/2 dt, as its kicks apply the force, which with the shadow term
    makes the balance of a linear body exact: round-off (measured 9e-16 and 3e-16 of the work;
    with f^(n+1) alone it was 15 % and 8 %, first order)."""
    res = []
    for cfl in (0.6, 0.3):
        lmp = _driven_block(scheme, cfl, "compute e all pfsph/global\n")
        try:
            dt = lmp.extract_global("dt")
            lmp.command(f"run {int(round(0.01 / dt))}")
            e = global_vector(lmp, "e", 19)
            wext, bal = e[14], e[18]
            assert abs(wext) > 1e-3, "the driven layer did no work: the test would say nothing"
            res.append(abs(bal) / abs(wext))
        finally:
            lmp.close()
    if scheme == "verlet":
        assert max(res) < 1e-12, res
        return
    assert res[0] < 0.1, res  # (rk2 without dissipation gains energy: 7.5 % here at cfl 0.6)
    assert res[1] < 0.3 * res[0], res  # second order: a quarter per halving (first order: a half)


@pytest.mark.parametrize("scheme", ["verlet", "rk2"])
def test_the_balance_is_the_sum_of_the_elements_beside_it(scheme):
    """compute pfsph/global reports the parts of its balance: c_e[19] = c_e[3] + c_e[21] - c_e[20]
    - c_e[15] at every step, with E0 (c_e[20]) the energy (with its shadow term) at the first
    run's setup, kept by later runs, and the leapfrog's shadow term (c_e[21]) -sum dt^2 |f|^2 / (8 m) over the particles from
    the force of the last kick (0 under rk2).  A spinning, vibrating 2D block with D4, D2, the
    projection and a force fix, whose velocities are set before the first run; the balance of a
    compute of a group is the whole body's too."""
    dim, n = 2, 10
    lmp = make_block(
        dim,
        n,
        extra=f"fix step all pfsph/integrate scheme {scheme}\n"
        "fix push all addforce 50.0 -20.0 0.0\n"
        "compute e all pfsph/global detectors no\n"
        "group half id <= 50\n"
        "compute eg half pfsph/global detectors no\n"
        "compute vol all pfsph/atom vol\n"
        "thermo_style custom step c_e[3] c_e[19]\n",
    )
    try:
        _set_velocity(lmp, dim, n, "spin+vibrate")  # (its 'run 0' is the first setup)
        e = global_vector(lmp, "e", 21)
        E0 = e[19]  # (the fix's own sum of the energy: the last bits may differ from c_e[3]'s)
        assert E0 > 0.0 and E0 == pytest.approx(e[2] + e[20], rel=1e-14) and abs(e[18]) <= 1e-14 * E0
        lmp.command("fix ev all vector 1 c_e[3] c_e[15] c_e[19] c_e[20] c_e[21]")
        lmp.command("run 100")
        hist = np.array([[lmp.extract_fix("ev", LMP_STYLE_GLOBAL, 2, i, j) for j in range(5)] for i in range(101)])
        E, W, bal, e0, shadow = hist.T
        assert np.all(e0 == E0), "E0 changed during the run"
        assert np.abs(bal - (E + shadow - e0 - W)).max() <= 1e-12 * E0
        assert abs(W[-1]) > 1e-3 * E0 and bal[-1] < 0.0  # the force fix worked, the dissipation took energy
        # the shadow term from the force the integrator left in f (the last kick's)
        m = RHO * np.array(
            lmp.numpy.extract_compute("vol", LMP_STYLE_ATOM, LMP_TYPE_VECTOR)[: len(atom_view(lmp, "f"))]
        )
        f = atom_view(lmp, "f")[:, :dim]
        dt = lmp.extract_global("dt")
        expect = -np.sum(dt * dt * np.sum(f * f, axis=1) / (8.0 * m)) if scheme == "verlet" else 0.0
        assert shadow[-1] == pytest.approx(expect, rel=1e-12, abs=1e-300)
        if scheme == "verlet":
            assert shadow[-1] < -1e-9 * E0  # the term the test compares is not a zero
        # a compute of a group reports the same whole-body balance (its energies are the group's)
        e, eg = global_vector(lmp, "e", 21), global_vector(lmp, "eg", 21)
        assert eg[2] < 0.9 * e[2]
        assert np.all(eg[14:] == e[14:]), (eg[14:], e[14:])
        # a second run keeps E0
        lmp.command("run 10")
        assert global_vector(lmp, "e", 21)[19] == E0
    finally:
        lmp.close()
