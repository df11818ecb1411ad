"""fix pfsph/contact: the stiffness table of docs/fix_pfsph_contact.md.

Two 5-particle-wide neo-Hookean blocks (E 1 MPa, nu 0.3, rho0 1000; the test suite's block of
tests/styles/test_contact.py), the striker at 2 m/s onto a block at rest, for 0.3 s, in 2D plane
strain and in 3D, under each scheme and stiffness: the closest approach r/d during the contact,
the largest rise of the balance E - E0 - W_ext (compute pfsph/global c_ID[19]) over E0, the
energy lost at the end, and the two blocks' speeds after.

    .venv/bin/python benchmarks/contact_stiffness.py        (about 10 s)
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "tests"), str(ROOT / "tests" / "styles")]

from test_contact import _collision, _gvec  # noqa: E402

from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR  # noqa: E402


def main() -> None:
    print("dim scheme  stiffness closest  rise/E0   lost   striker struck")
    for dim in (2, 3):
        for scheme in ("verlet", "rk3", "rk2"):
            for kc in (0.25, 0.5, 1.0):
                lmp = _collision(dim, contact=False, scheme=scheme)
                try:
                    lmp.command(f"fix touch all pfsph/contact stiffness {kc}")
                    lmp.command("run 0")
                    dt = lmp.extract_global("dt")
                    closest, rise = 1.0, 0.0
                    for _ in range(int(0.3 / dt) // 2):
                        lmp.command("run 2 pre no post no")
                        closest = min(closest, lmp.extract_fix("touch", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR, 1))
                        rise = max(rise, _gvec(lmp, "e", 21)[18])
                    e = _gvec(lmp, "e", 21)
                    print(
                        f"{dim}   {scheme:7s} {kc:9.2f} {closest:7.3f} {rise / e[19]:9.2e} {-e[18] / e[19]:6.3f}"
                        f" {lmp.extract_variable('va'):7.3f} {lmp.extract_variable('vb'):6.3f}"
                    )
                finally:
                    lmp.close()


if __name__ == "__main__":
    main()
