"""pfsph.vtk on a real dump (the bending example) and the Python-driven example
examples/python/run_bending.py."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import EXAMPLES, run_lmp
from pfsph.io import read_dump

meshio = pytest.importorskip("meshio")

from pfsph import vtk  # noqa: E402

BENDING = EXAMPLES / "bending" / "in.bending"


def test_bending_dump_to_vtu(tmp_path):
    rc, out = run_lmp(BENDING, vars={"n": 5, "tend": 0.05, "tdump": 0.01}, cwd=tmp_path)
    assert rc == 0, out[-3000:]
    dump = tmp_path / "dump.bending"
    frames = read_dump(dump)
    assert len(frames) >= 3
    natoms = frames[0].natoms
    assert natoms == 5 * 5 * 25  # dx = 0.25: 25 layers over 6 m

    paths = vtk.convert([dump], tmp_path / "vtk")
    vtus, pvd = paths[:-1], paths[-1]
    assert pvd.suffix == ".pvd" and len(vtus) == len(frames)
    listed = vtk.read_pvd(pvd)
    assert [f for _, f in listed] == [p.name for p in vtus]
    assert [t for t, _ in listed] == [float(fr.timestep) for fr in frames]

    for fr, p in zip(frames, vtus):
        m = meshio.read(p)
        assert m.points.shape == (natoms, 3)
        for name in ("id", "pressure", "J", "vonmises"):
            assert name in m.point_data, name
            assert np.all(np.isfinite(m.point_data[name]))
        assert m.cells[0].type == "vertex" and len(m.cells[0].data) == natoms
        # points and fields follow atom ID order, matching the dump
        s = fr.sorted()
        np.testing.assert_allclose(m.points, np.column_stack([s.col(c) for c in "xyz"]))
        np.testing.assert_allclose(m.point_data["J"], s.col("J"))
    last = meshio.read(vtus[-1])
    assert np.ptp(last.point_data["pressure"]) > 0  # a real, non-trivial field
    assert np.all(last.point_data["J"] > 0)


def test_python_example_run_bending(tmp_path):
    """examples/python/run_bending.py at a tiny size: runs through the lammps module, writes a PNG."""
    script = EXAMPLES / "python" / "run_bending.py"
    png = tmp_path / "tiny.png"
    env = dict(os.environ, MPLBACKEND="Agg")
    r = subprocess.run(
        [
            sys.executable,
            str(script),
            "--n",
            "5",
            "--tend",
            "0.02",
            "--chunks",
            "4",
            "--out",
            str(png),
            "--no-progress",
        ],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert png.is_file() and png.stat().st_size > 10_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "625 particles" in r.stdout
    # tip moves with the initial 10 m/s (about 0.2 m in 0.02 s) and det F equals compute J
    line = next(ln for ln in r.stdout.splitlines() if "tip u_x" in ln)
    ux = float(line.split("s:")[1].split("m")[0])
    assert 0.1 < ux < 0.3, line
    err = float(line.rsplit("|det F - J|", 1)[1])
    assert err < 1e-10, line
