"""The volumetric D4 of fix pfsph/integrate (keyword kappaj, docs/theory.md (32b)-(32d)).

    dJ/dt = c_j L*(L pi),   as the F rate (dJ/dt / (D J)) F,   c_j = kappaj c_p hmin^3 / K

* The identities, read from one leapfrog step with the term on and off (the drift is the same in
  both, the term is the only difference): it changes J alone (F_on F_off^-1 is a multiple of the
  identity), keeps the body's volume (sum V dJ/dt = 0), removes strain energy
  (sum V pi dJ/dt = c_j |L pi|^2 > 0) and vanishes on an affine pressure field.
* On the bending column it smooths the pressure (the roughness eta_p falls), and the energy it
  removes is in the balance of compute pfsph/global (with D4's), which closes.
* Continuation, restart and rank counts: the same bits (it adds L pi to a halo exchange).
* Errors name the keyword."""

from __future__ import annotations

import numpy as np
import pytest
from test_jst_terms import COLUMN, DX, block

from conftest import DECKS, run_lmp
from pfsph.io import error_lines

from lammps import LMP_STYLE_ATOM, LMP_STYLE_GLOBAL, LMP_TYPE_ARRAY, LMP_TYPE_VECTOR

K = 1e6 / (3 * (1 - 2 * 0.3))  # the bulk modulus of test_jst_terms.block's material


def _block_step(kappaj: float, Jfun):
    """test_jst_terms.block (a free 7^3 block) at rest with F = J^(1/3) I, J = Jfun(X) per
    particle, one leapfrog step; returns (X, F after the step, J set, volumes, dt)."""
    from lammps import lammps

    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    n, X = block(lmp, f"scheme verlet kappa2 0 kappaj {kappaj} dstrain none angmom no")
    J = Jfun(X)
    F = lmp.numpy.extract_fix("PFSPH_STATE", LMP_STYLE_ATOM, LMP_TYPE_ARRAY)
    F[:n] = (np.cbrt(J)[:, None] * np.eye(3).reshape(1, 9)).copy()
    dt = lmp.extract_global("dt")
    lmp.command("run 1")
    Fn = lmp.numpy.extract_fix("PFSPH_STATE", LMP_STYLE_ATOM, LMP_TYPE_ARRAY)[:n].copy().reshape(n, 3, 3)
    lmp.close()
    # (every particle's reference volume is the lattice cell's: mass / rho0)
    return X, Fn, J, np.full(n, DX**3), dt


def _rates(kappaj, Jfun):
    """The term's dJ/dt per particle from one step with it and one without (the same drift)."""
    X, Foff, J, vol, dt = _block_step(0.0, Jfun)
    _, Fon, _, _, _ = _block_step(kappaj, Jfun)
    A = np.einsum("nij,njk->nik", Fon, np.linalg.inv(Foff)) - np.eye(3)
    Joff = np.linalg.det(Foff)
    return A, 3.0 * Joff * A[:, 0, 0] / dt, J, vol, X


def _checker(X):
    return (-1.0) ** np.round(X / DX).sum(axis=1)


def test_volumetric_d4_changes_J_alone_keeps_the_volume_and_removes_energy():
    """docs/theory.md (32c): a rough J field (a checkerboard and noise on a smooth one)."""

    def rough(X):
        noise = np.random.default_rng(7).standard_normal(len(X))
        return 1.0 + 0.004 * _checker(X) + 0.002 * noise + 0.01 * X[:, 2]

    A, rate, J, vol, X = _rates(0.03, rough)
    scale = np.abs(A).max()
    assert scale > 1e-9  # it acted
    # a multiple of the identity: only J changes
    off = A - np.einsum("n,ij->nij", A[:, 0, 0], np.eye(3))
    assert np.abs(off).max() < 1e-9 * scale + 1e-15
    # the volume sum V dJ/dt is kept
    assert abs(np.sum(vol * rate)) < 1e-8 * np.sum(vol * np.abs(rate))
    # strain energy removed: dE/dt = -sum V pi dJ/dt with pi = -K (J - 1), and sum V pi dJ/dt > 0
    pi = -K * (J - 1.0)
    assert np.sum(vol * pi * rate) > 0.0
    # and it damps the checkerboard: J falls where the checkerboard raised it
    assert np.sum(vol * rate * _checker(X)) < 0.0


def test_volumetric_d4_vanishes_on_an_affine_pressure_field():
    """docs/theory.md (32c): L annihilates affine fields, so J affine in X is left alone."""
    A_rough = _rates(0.03, lambda X: 1.0 + 0.004 * _checker(X))[0]
    A_affine = _rates(0.03, lambda X: 1.0 + 0.01 * X[:, 0] - 0.02 * X[:, 1] + 0.005 * X[:, 2])[0]
    assert np.abs(A_affine).max() < 1e-9 * np.abs(A_rough).max()


def _column(extra: str, t: float):
    from lammps import lammps

    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    lmp.commands_string(COLUMN)
    lmp.command(f"fix step all pfsph/integrate {extra}")
    lmp.command("run 0 post no")
    nsteps = int(round(t / lmp.extract_global("dt")))
    eta, bal = [], []
    for _ in range(10):
        lmp.command(f"run {nsteps // 10} pre no post no")
        e = [lmp.numpy.extract_compute("e", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)[k] for k in range(19)]
        eta.append(e[10])
        bal.append(e)
    lmp.close()
    return np.array(eta), np.array(bal)


@pytest.mark.parametrize("scheme", ["verlet", "rk2"])
def test_volumetric_d4_smooths_the_pressure_and_its_energy_is_in_the_balance(scheme):
    """The small bending column to 0.2 s: with kappaj the pressure roughness eta_p is lower at
    every sample; the energy the term removes is counted with D4's (c_e[16], index 15 here), so that
    E - E0 - W_ext (c_e[19]) matches minus the removed energy (D4 + D2 - projection work)
    to the time-integration error, and E never grows."""
    eta0, _ = _column(f"scheme {scheme} kappaj 0", 0.2)
    eta1, b = _column(f"scheme {scheme} kappaj 0.03125", 0.2)
    assert np.all(eta1[2:] < eta0[2:]), (eta0, eta1)
    assert eta1.mean() < 0.8 * eta0.mean(), (eta0.mean(), eta1.mean())
    E0 = b[0, 2] - b[0, 18] - b[0, 14]  # E - (E - E0 - W_ext) - W_ext
    residual = b[:, 18] + b[:, 15] + b[:, 16] - b[:, 17]
    assert np.all(b[:, 18] <= 1e-9 * abs(E0)), b[:, 18]
    assert np.abs(residual).max() < 2e-3 * abs(E0), (residual, b[:, 15])
    assert b[-1, 15] > 0.01 * abs(E0)


def _deck(tmp_path, name, np_=1, **v):
    wd = tmp_path / name
    wd.mkdir()
    rc, out = run_lmp(DECKS / "step_limit.lmp", np=np_, vars=v, cwd=wd, timeout=120)
    assert rc == 0, out[-2000:]
    # the leapfrog changes F after its evaluation: the energy of the step is that of the changed F,
    # so a second run does not find the energy changed since the first
    assert "between runs" not in out, out[-3000:]
    return (wd / "final.dump").read_text().split("ITEM: ATOMS")[1]


@pytest.mark.mpi
@pytest.mark.parametrize("scheme", ["verlet", "rk2"])
def test_volumetric_d4_continues_restarts_and_splits_to_the_bit(tmp_path, scheme):
    """The punched strip of tests/decks/step_limit.lmp with kappaj: run 24 = run 12 + run 12 =
    restart written on 1 rank and read on 2, and 2 ranks = 1 rank (L pi goes to the ghosts)."""
    v = {"scheme": scheme, "extra": "kappaj 0.03", "nfirst": 12, "nsecond": 12}
    full = _deck(tmp_path, "full", **v)
    assert full != _deck(tmp_path, "off", **{**v, "extra": "kappaj 0"})  # it acts
    assert _deck(tmp_path, "split", mode="split", **v) == full
    assert _deck(tmp_path, "np2", np_=2, **v) == full
    first = tmp_path / "first"
    first.mkdir()
    rc, out = run_lmp(DECKS / "step_limit.lmp", vars={**v, "mode": "first"}, cwd=first, timeout=120)
    assert rc == 0, out[-2000:]
    assert _deck(tmp_path, "second", np_=2, mode="second", restart=str(first / "state.restart"), **v) == full


@pytest.mark.parametrize(
    "extra, message",
    [
        ("kappaj -1", "kappaj"),
        ("kappaj abc", "kappaj"),
        ("kappaj 0.5 cfl 0.75", "not stable with scheme verlet and kappaj 0.5"),
    ],
)
def test_volumetric_d4_bad_values_name_the_keyword(tmp_path, extra, message):
    wd = tmp_path / "bad"
    wd.mkdir()
    rc, out = run_lmp(DECKS / "step_limit.lmp", vars={"extra": extra, "nfirst": 1, "nsecond": 1}, cwd=wd, timeout=60)
    errs = " ".join(error_lines(out))
    assert rc != 0 and message in errs, out[-1500:]


def test_volumetric_d4_leaves_the_default_kappa4_alone_and_is_reported():
    """A nearly incompressible column (nu 0.49), where the default kappa4 is lowered for the
    default cfl: with a kappaj above that value the default kappa4 is still the one it is without
    kappaj, and the default cfl is lowered for kappaj instead; f_ID[7] is kappaj."""
    from lammps import lammps

    def settings(kj):
        lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        lmp.commands_string(COLUMN.replace("nu 0.45", "nu 0.49"))
        lmp.command(f"fix step all pfsph/integrate kappaj {kj}")
        lmp.command("run 0 post no")
        v = [lmp.extract_fix("step", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR, k) for k in range(7)]
        lmp.close()
        return v

    off, on = settings(0), settings(0.02)
    assert off[2] < 0.03125  # the default kappa4 was lowered for this body
    assert on[2] == off[2]
    assert off[1] == pytest.approx(0.75) and on[1] < off[1]  # the cfl, lowered for kappaj
    assert on[1] == pytest.approx(0.9 * on[4])  # to 0.9 of its largest stable cfl
    assert off[6] == 0.0 and on[6] == 0.02


def test_a_kappaj_that_costs_many_steps_warns(tmp_path):
    wd = tmp_path / "big"
    wd.mkdir()
    rc, out = run_lmp(DECKS / "step_limit.lmp", vars={"extra": "kappaj 1", "nfirst": 1, "nsecond": 1}, cwd=wd)
    assert rc == 0, out[-2000:]
    assert "WARNING: fix pfsph/integrate: kappaj 1 is stable only at cfl" in out, out[-2000:]


def test_volumetric_d4_needs_formulation_pF(lmp):
    lmp.commands_string(COLUMN.replace("pair_style pfsph hratio 1.3", "pair_style pfsph hratio 1.3 formulation disp"))
    lmp.command("fix step all pfsph/integrate kappaj 0.03")
    with pytest.raises(Exception, match="kappaj needs formulation pF"):
        lmp.command("run 0 post no")


def test_volumetric_d4_is_the_same_with_the_lean_bond_store():
    """store lean reads each bond's reverse record from the partner's row: the term's bond sum
    takes the same values there, so the trajectory is the same to the bit."""
    from lammps import lammps

    x = {}
    for store in ("", " store lean"):
        lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        lmp.commands_string(COLUMN.replace("pair_style pfsph hratio 1.3", "pair_style pfsph hratio 1.3" + store))
        lmp.command("fix step all pfsph/integrate kappaj 0.03125")
        lmp.command("run 40")
        n = lmp.extract_global("nlocal")
        order = np.argsort(lmp.numpy.extract_atom("id")[:n])
        x[store] = lmp.numpy.extract_atom("x")[:n][order].copy()
        lmp.close()
    assert np.array_equal(x[""], x[" store lean"])
