"""The bond store and the partners' per-particle arrays are asked for as transparent huge pages
before their first write (src/lammps/huge_pages.h, docs/fix_pfsph_state.md "Bond storage").
Under the kernel's usual 'madvise' setting, memory that is advised only after it has been
written stays in 4 KiB pages: the build before this one advised the pools after filling them,
and a 50^3 block had 32 MB of its 880 MB in huge pages. Skipped where the kernel has THP off."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

from _physics_helpers import make_block

THP = Path("/sys/kernel/mm/transparent_hugepage/enabled")


def _thp_mode() -> str | None:
    if not sys.platform.startswith("linux") or not THP.exists():
        return None
    m = re.search(r"\[(\w+)\]", THP.read_text())
    return m.group(1) if m else None


def _anon_huge_kb() -> int:
    for ln in Path("/proc/self/smaps_rollup").read_text().splitlines():
        if ln.startswith("AnonHugePages:"):
            return int(ln.split()[1])
    raise AssertionError("no AnonHugePages line in /proc/self/smaps_rollup")


@pytest.mark.skipif(_thp_mode() not in ("madvise", "always"), reason="the kernel gives no transparent huge pages")
def test_bond_store_is_in_huge_pages():
    """A free 30^3 block (27000 particles, more than 62 bonds each on average): its two operator
    streams alone take more than 27000 x 62 x 2 x 32 B = 107 MB. At least half of that must be in huge pages while the
    instance lives (the old advice-after-write gave a few per cent)."""
    before = _anon_huge_kb()
    lmp = make_block(3, 30, extra="\nfix step all pfsph/integrate\n")
    try:
        lmp.command("run 0")
        gained_mb = (_anon_huge_kb() - before) / 1024.0
    finally:
        lmp.close()
    streams_mb = 27000 * 62 * 2 * 32 / 1.0e6  # at least 62 bonds per particle on average here
    assert gained_mb >= 0.5 * streams_mb, f"{gained_mb:.1f} MB in huge pages, streams {streams_mb:.0f} MB"
