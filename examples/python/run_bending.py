"""The bending column (examples/bending) driven from Python through the ``lammps`` module.

    python run_bending.py [--n 7] [--tend 0.5] [--chunks 60] [--out bending_python.png]

Builds the 1 x 1 x 6 m Neo-Hookean column with LAMMPS commands, runs it in chunks
(``run N start 0 stop M pre no post no``) under a tqdm progress bar, pulls the per-particle
state as numpy arrays after every chunk (positions, compute pfsph/atom, the deformation
gradient F of fix PFSPH_STATE) and writes a PNG: the tip-centre displacement history, J = det F
from F against compute pfsph/atom's J, and the pressure on the deformed mid-plane Y = 0 at
three times.  Serial (one MPI rank): the arrays are the local ones.
"""

import argparse
import math
import time

import numpy as np

import pfsph  # noqa: F401  (first: preloads libmpi for the lammps module)

from lammps import LMP_STYLE_ATOM, LMP_STYLE_GLOBAL, LMP_TYPE_ARRAY, LMP_TYPE_VECTOR, lammps


def build(lmp, n, nu=0.45, v0=10.0, hratio=1.3, E=17e6, rho=1100.0, L=6.0):
    """The bending column of examples/bending/in.bending, command by command."""
    dx = 1.0 / (n - 1)
    org = ((n - 1) % 2) * 0.5
    lmp.commands_string(f"""
        units           si
        dimension       3
        boundary        s s s
        atom_modify     map array
        lattice         sc {dx} origin {org} {org} 0
        region          column block {-0.5 - 0.5 * dx} {0.5 + 0.5 * dx} {-0.5 - 0.5 * dx} {0.5 + 0.5 * dx} {-0.5 * dx} {L + 0.5 * dx} units box
        create_box      1 column
        create_atoms    1 region column
        mass            1 {rho * dx**3}
        pair_style      pfsph hratio {hratio}
        pair_coeff      * * neohookean rho {rho} E {E} nu {nu}
        neighbor        {dx} bin
        region          base block INF INF INF INF INF {0.5 * dx} units box
        group           base region base
        velocity        all set {v0} 0 0 units box
        fix             clamp base pfsph/velocity 0 0 0
        fix             step all pfsph/integrate
        compute         e all pfsph/global
        compute         s all pfsph/atom pressure J vonmises dx dy dz
        thermo_style    custom step time c_e[1] c_e[2] c_e[3] c_e[10]
        thermo          0
    """)
    cp = math.sqrt(E * (1 - nu) / ((1 + nu) * (1 - 2 * nu)) / rho)
    return 0.75 * hratio * dx / cp  # the default scheme's (verlet) cfl 0.75 step (estimate)


def state(lmp):
    """Per-particle state sorted by atom ID: reference X, current x, compute s, F (n x 3 x 3)."""
    nlocal = lmp.extract_global("nlocal")
    ids = lmp.numpy.extract_atom("id")[:nlocal]
    order = np.argsort(ids)
    x = np.array(lmp.numpy.extract_atom("x")[:nlocal])[order]
    s = np.array(lmp.numpy.extract_compute("s", LMP_STYLE_ATOM, LMP_TYPE_ARRAY)[:nlocal])[order]
    F = np.array(lmp.numpy.extract_fix("PFSPH_STATE", LMP_STYLE_ATOM, LMP_TYPE_ARRAY)[:nlocal])
    F = F[order].reshape(-1, 3, 3)  # row-major: F[:, i, j] = F_ij
    u = s[:, 3:6]
    return {"X": x - u, "x": x, "p": s[:, 0], "J": s[:, 1], "vm": s[:, 2], "u": u, "F": F}


def energies(lmp):
    """The global vector of compute pfsph/global (1 kinetic, 2 strain, 3 total, ..., 10 min J)."""
    return np.array(lmp.numpy.extract_compute("e", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=7, help="particles across the 1 m section (odd)")
    ap.add_argument("--tend", type=float, default=0.5, help="end time (s)")
    ap.add_argument("--nu", type=float, default=0.45)
    ap.add_argument("--chunks", type=int, default=60, help="number of run chunks (samples)")
    ap.add_argument("--out", default="bending_python.png")
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args()

    from tqdm import tqdm

    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    dt_est = build(lmp, a.n, nu=a.nu)
    lmp.command("run 0 post no")  # setup: neighbour lists, reference bonds, F = I
    dt = lmp.extract_global("dt")  # the integrator's step (fix pfsph/integrate sets it)
    if not dt or dt <= 0 or dt > 1:
        dt = dt_est
    nsteps = max(a.chunks, math.ceil(a.tend / dt))
    chunk = max(1, nsteps // a.chunks)
    nsteps = chunk * math.ceil(nsteps / chunk)

    s0 = state(lmp)
    X = s0["X"]
    tip = np.argmin(np.hypot(X[:, 0], X[:, 1]) + np.abs(X[:, 2] - X[:, 2].max()))
    mid = np.abs(X[:, 1] - X[np.argmin(np.abs(X[:, 1])), 1]) < 1e-9  # the plane Y closest to 0
    t_hist, ux_hist, ke_hist, errJ = [0.0], [0.0], [energies(lmp)[0]], []
    snaps = [(0.0, s0)]
    want = [a.tend / 3, 2 * a.tend / 3, a.tend]
    t0 = time.time()
    with tqdm(total=nsteps, unit="step", disable=a.no_progress) as bar:
        for _k in range(0, nsteps, chunk):
            lmp.command(f"run {chunk} start 0 stop {nsteps} pre no post no")
            bar.update(chunk)
            t = lmp.get_thermo("time")
            st = state(lmp)
            t_hist.append(t)
            ux_hist.append(st["u"][tip, 0])
            ke_hist.append(energies(lmp)[0])
            errJ.append(np.max(np.abs(np.linalg.det(st["F"]) - st["J"])))
            if want and t >= want[0] - 0.5 * chunk * dt:
                snaps.append((t, st))
                want.pop(0)
            bar.set_postfix(t=f"{t:.3f}", tip_ux=f"{ux_hist[-1]:.3f}")
    wall = time.time() - t0
    minJ = energies(lmp)[9]
    lmp.close()
    print(
        f"{len(X)} particles, {nsteps} steps in {wall:.1f} s; tip u_x at t = {t_hist[-1]:.3f} s: "
        f"{ux_hist[-1]:.4f} m, peak {max(ux_hist):.4f} m; min J {minJ:.4f}; "
        f"max |det F - J| {max(errJ):.2e}"
    )

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(11, 7.5))
    gs = fig.add_gridspec(2, 4, height_ratios=[1, 1.6])
    ax = fig.add_subplot(gs[0, :])
    ax.plot(t_hist, ux_hist, "-", label="tip centre $u_x$ (m)")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("$u_x$ (m)")
    ax.grid(alpha=0.3)
    ax2 = ax.twinx()
    ax2.plot(t_hist, np.array(ke_hist) / ke_hist[0], "C1--", label="kinetic energy / KE$_0$")
    ax2.set_ylabel("KE / KE$_0$")
    ax.legend(loc="upper left")
    ax2.legend(loc="lower right")
    ax.set_title(f"bending column from Python: {len(X)} particles, nu = {a.nu}")
    pall = np.concatenate([st["p"][mid] for _, st in snaps])
    vmax = max(np.max(np.abs(pall)), 1.0)
    for j, (t, st) in enumerate(snaps[:4]):
        axs = fig.add_subplot(gs[1, j])
        sc = axs.scatter(st["x"][mid, 0], st["x"][mid, 2], c=st["p"][mid], cmap="coolwarm", vmin=-vmax, vmax=vmax, s=18)
        axs.set_aspect("equal")
        axs.set_xlim(-1, 5)
        axs.set_ylim(-0.3, 6.5)
        axs.set_title(f"t = {t:.3f} s")
        axs.set_xlabel("x (m)")
        if j == 0:
            axs.set_ylabel("z (m)  (mid-plane Y = 0)")
    fig.colorbar(sc, ax=fig.axes[2:], label="pressure (Pa)", shrink=0.9)
    fig.savefig(a.out, dpi=110)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
