"""Key figures of a bouncing-block run (in.bouncing): reads the history file (fix ave/time).

    python analyse.py [bounce.dat] [--plot bouncing.png]

History columns: step t z_cm vz_cm E f_gravity f_floor E_total D4 D2 W_proj balance minJ, with
E = kinetic + strain energy of the block (c_e[3]), the potential energies of gravity and of the
wall, E_total their sum, the energy D4 and D2 removed, the projection's work and the balance
E - E0 - W_ext (compute pfsph/global c_e[16] ... c_e[19]).  A contact is a run of samples with
wall energy > 0; the coefficient of restitution is -vz after / vz before it, and the energy lost
in the bounce the drop of E_total from before the contact to the next apex (where the ringing the
impact started has been damped, or not).
"""

import argparse

import numpy as np

from pfsph.analysis import read_history


def contacts(wall):
    """(first, last) sample indices of each run of samples in contact (wall energy > 0)."""
    on = wall > 0.0
    out, k = [], 0
    while k < len(on):
        if on[k]:
            j = k
            while j + 1 < len(on) and on[j + 1]:
                j += 1
            out.append((k, j))
            k = j + 1
        else:
            k += 1
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("hist", nargs="?", default="bounce.dat")
    ap.add_argument("--plot", default=None)
    a = ap.parse_args()
    h = read_history(a.hist)
    t, z, vz, E, eg, ew, et = (h[:, k] for k in range(1, 8))
    d4, d2, proj, bal, minJ = (h[:, k] for k in range(8, 13))
    print(f"steps {int(h[-1, 0])}, end time {t[-1]:.6g} s, min J {minJ.min():.6f}")
    print(f"total energy (block + gravity + wall): start {et[0]:.6g} J, end {et[-1]:.6g} J ({et[-1] / et[0] - 1:+.3%})")
    removed = d4[-1] + d2[-1]
    print(
        f"energy removed by D4 {d4[-1]:.4g} J, by D2 {d2[-1]:.4g} J, projection work {proj[-1]:.3g} J; "
        f"balance E - E0 - W_ext {bal[-1]:.4g} J (the total energy's change {et[-1] - et[0]:.4g} J)"
    )
    if removed > 0:
        print(f"balance against the energy removed: {(bal[-1] - proj[-1] + removed) / removed:+.2%} of it")
    rows = contacts(ew)
    print("bounce  t_contact (s)  duration (ms)  vz before  vz after  restitution  E_total lost to the apex")
    for n, (i, j) in enumerate(rows, 1):
        rising = np.nonzero((np.arange(len(t)) > j) & (vz <= 0.0))[0]
        if i == 0 or not len(rising):
            continue  # no apex after this contact within the run
        apex = rising[0]
        before, after = vz[i - 1], vz[j + 1]
        lost = 1.0 - et[apex] / et[i - 1]
        print(
            f"{n:6d}  {t[i]:13.4f}  {1e3 * (t[j + 1] - t[i - 1]):13.2f}  {before:9.4f}  {after:8.4f}  "
            f"{-after / before:11.4f}  {lost:24.2%}"
        )
    if a.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        ax[0].plot(t, z, "k")
        ax[0].set_ylabel("centre of mass height (m)")
        series = (
            ("total", et),
            ("block: kinetic + strain", E),
            ("gravity", eg),
            ("wall", ew),
            ("removed by D4 + D2", d4 + d2),
        )
        for lab, y in series:
            ax[1].plot(t, y, label=lab)
        ax[1].set_ylabel("energy (J)")
        ax[1].set_xlabel("t (s)")
        ax[1].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(a.plot, dpi=110)
        print(f"wrote {a.plot}")


if __name__ == "__main__":
    main()
