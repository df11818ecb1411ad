"""First period and damping of the cantilever example against Euler-Bernoulli beam theory.

    python analyse.py [tip.dat] [--L 1.0] [--h 0.1] [--E 200e9] [--rho 7850] [--plot tip.png]

Reads the history the deck writes (step, t, tip ux, kinetic, strain, total energy).  The period is twice the
mean spacing of the zero crossings of the tip displacement (interpolated linearly); the
damping is the logarithmic decrement per period, 2 ln(A_k / A_k+1) averaged over successive
half-period extrema A_k of |u|, and the energy lost per period is 1 - (E_end / E0)^(T1 / t_end).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

BETA1 = 1.875104069


def euler_bernoulli_period(L: float, h: float, E: float, rho: float) -> float:
    return 2.0 * math.pi / (BETA1**2 * math.sqrt(E * h * h / (12.0 * rho * L**4)))


def crossings(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """times where u changes sign, by linear interpolation (t = 0 counts: the beam starts at rest
    position with the mode's velocity)"""
    k = np.nonzero(np.sign(u[:-1]) * np.sign(u[1:]) < 0.0)[0]
    tz = t[k] - u[k] * (t[k + 1] - t[k]) / (u[k + 1] - u[k])
    return np.concatenate([t[:1], tz]) if u[0] == 0.0 else tz


def half_period_extrema(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """the largest |u| between successive zero crossings (either direction)"""
    z = np.concatenate([[0], np.nonzero(np.sign(u[:-1]) * np.sign(u[1:]) < 0.0)[0]])
    return np.array([np.abs(u[a + 1 : b + 1]).max() for a, b in zip(z[:-1], z[1:])])


def analyse(path: str, L: float, h: float, E: float, rho: float) -> dict:
    d = np.loadtxt(path, comments="#")
    t, u, etot = d[:, 1], d[:, 2], d[:, 5]  # after the step column of fix ave/time
    teb = euler_bernoulli_period(L, h, E, rho)
    z = crossings(t, u)
    if len(z) < 3:
        raise SystemExit(f"{path}: fewer than three zero crossings; run longer (-var periods)")
    T1 = float(2.0 * (z[-1] - z[0]) / (len(z) - 1))
    A = half_period_extrema(t, u)
    delta = float(2.0 * np.mean(np.log(A[:-1] / A[1:]))) if len(A) >= 2 else float("nan")
    loss = 1.0 - (etot[-1] / etot[0]) ** (T1 / (t[-1] - t[0]))
    return {
        "T1": T1,
        "T_EB": teb,
        "ratio": T1 / teb,
        "log_decrement": delta,
        "energy_loss_per_period": loss,
        "t": t,
        "u": u,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("path", nargs="?", default="tip.dat")
    ap.add_argument("--L", type=float, default=1.0)
    ap.add_argument("--h", type=float, default=0.1)
    ap.add_argument("--E", type=float, default=200e9)
    ap.add_argument("--rho", type=float, default=7850.0)
    ap.add_argument("--plot", default=None, help="write the tip history to this PNG")
    a = ap.parse_args()
    r = analyse(a.path, a.L, a.h, a.E, a.rho)
    print(f"T1 = {r['T1']:.6g} s, T_EB = {r['T_EB']:.6g} s, T1/T_EB = {r['ratio']:.4f}")
    print(
        f"log decrement per period {r['log_decrement']:.4g}, energy lost per period {100 * r['energy_loss_per_period']:.3f} %"
    )
    if a.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 3.5))
        ax.plot(1e3 * r["t"], 1e3 * r["u"], lw=1.2)
        ax.set_xlabel("t (ms)")
        ax.set_ylabel("tip u_x (mm)")
        ax.set_title(f"cantilever: T1/T_EB = {r['ratio']:.3f}, log decrement {r['log_decrement']:.3g} per period")
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(a.plot, dpi=120)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
