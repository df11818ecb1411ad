"""Key figures of a bending-column run (in.bending): reads the history file (fix ave/time) and,
if present, the dump for the pressure-smoothness indicator eta_p (formulation.md §10, §C6).

    python analyse.py [tip.dat] [dump.bending] [--plot tip.png]

History columns: step t KE SE TE minJ tip_ux tip_uz pmax pmin,
then (if present) the detectors of compute pfsph/global: eta_p c_N hg rough.
"""
import argparse
import os

import numpy as np

from pfsph.analysis import read_history, energy_figures, read_dump, shepard_eta, eta_history, plugin_detectors, print_detectors


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("hist", nargs="?", default="tip.dat")
    ap.add_argument("dump", nargs="?", default="dump.bending")
    ap.add_argument("--plot", default=None)
    a = ap.parse_args()
    h = read_history(a.hist)
    t, E, minJ, ux = h[:, 1], h[:, 4], h[:, 5], h[:, 6]
    rf, emax, rise = energy_figures(t, E)
    k = np.argmax(np.abs(ux))
    print(f"steps {int(h[-1, 0])}, end time {t[-1]:.6g} s")
    print(f"min J over the run {minJ.min():.6g} (at t = {t[np.argmin(minJ)]:.4g} s)")
    print(f"energy: E0 = {E[0]:.6g} J, E_end/E0 = {rf:.6f}, max E/E0 - 1 = {emax:.3e}, "
          f"largest rise above the running minimum = {100 * rise:.3f} % of E0 "
          f"({'above' if rise > 0.005 else 'within'} 0.5 %)")
    print(f"tip-centre ux: peak {ux[k]:.6g} m at t = {t[k]:.4g} s; final {ux[-1]:.6g} m")
    s = np.where(np.diff(np.sign(ux[1:])) != 0)[0]
    if len(s):
        print(f"tip-centre ux first returns through 0 at t = {t[s[0] + 1]:.4g} s (half period)")
    print(f"pressure range over the run [{h[:, 9].min():.4g}, {h[:, 8].max():.4g}] Pa")
    print_detectors(h, 10)
    if os.path.exists(a.dump):
        eta = eta_history(a.dump)
        if len(eta):
            print(f"eta_p over {len(eta)} dump frames: mean {np.nanmean(eta[:, 1]):.4f}, "
                  f"fixed-normaliser mean {eta[:, 2].mean() / eta[:, 3].mean():.4f}")
    if a.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        ax[0].plot(t, ux)
        ax[0].set_ylabel("tip-centre $u_x$ (m)")
        ax[1].plot(t, E / E[0])
        ax[1].set_ylabel("$E/E_0$")
        ax[1].set_xlabel("t (s)")
        fig.tight_layout()
        fig.savefig(a.plot, dpi=120)


if __name__ == "__main__":
    main()
