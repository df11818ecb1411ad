"""pfsph.vtk: LAMMPS dump custom -> .vtu per frame + .pvd (ParaView), and the Python-driven
example examples/python/run_bending.py."""
from __future__ import annotations

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from conftest import read_dump, run_lmp

meshio = pytest.importorskip("meshio")

from pfsph import vtk  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BENDING = ROOT / "examples" / "bending" / "in.bending"


def _pvd_files(pvd: Path):
    root = ET.parse(pvd).getroot()
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def test_bending_dump_to_vtu(tmp_path):
    rc, out = run_lmp(BENDING, vars={"n": 5, "tend": 0.05, "tdump": 0.01}, cwd=tmp_path)
    assert rc == 0, out[-3000:]
    dump = tmp_path / "dump.bending"
    frames = read_dump(dump)
    assert len(frames) >= 3
    natoms = frames[0].natoms
    assert natoms == 5 * 5 * 25              # dx = 0.25: 25 layers over 6 m

    paths = vtk.convert([dump], tmp_path / "vtk")
    vtus, pvd = paths[:-1], paths[-1]
    assert pvd.suffix == ".pvd" and len(vtus) == len(frames)
    listed = _pvd_files(pvd)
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
    assert np.ptp(last.point_data["pressure"]) > 0          # a real, non-trivial field
    assert np.all(last.point_data["J"] > 0)


def test_raw_columns_vectors_and_many_files(tmp_path):
    """Unnamed c_s[k] columns, dx dy dz / vx vy vz vectors, one frame per file, the CLI."""
    def frame(step, shift):
        rows = "\n".join(f"{i} {i*0.1+shift} 0 0 {i*1.5} {shift} 0 0 {i} 0 0"
                         for i in (3, 1, 2))
        return ("ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS ss ss ss\n"
                "0 1\n0 1\n0 1\nITEM: ATOMS id x y z c_s[1] dx dy dz vx vy vz\n{}\n"
                ).format(step, rows)
    for k, step in enumerate((0, 10, 20)):
        (tmp_path / f"dump.{step}.txt").write_text(frame(step, 0.5 * k))
    files = sorted(tmp_path.glob("dump.*.txt"), key=lambda p: int(p.name.split(".")[1]))
    r = subprocess.run([sys.executable, "-m", "pfsph.vtk", *map(str, files), "-o",
                        str(tmp_path / "out"), "--name", "raw", "--dt", "0.5"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    pvd = tmp_path / "out" / "raw.pvd"
    assert [t for t, _ in _pvd_files(pvd)] == [0.0, 5.0, 10.0]
    m = meshio.read(tmp_path / "out" / "raw_0002.vtu")
    assert len(m.points) == 3
    np.testing.assert_allclose(m.point_data["id"], [1, 2, 3])
    np.testing.assert_allclose(m.point_data["c_s_1"], [1.5, 3.0, 4.5])
    np.testing.assert_allclose(m.point_data["displacement"], [[1, 0, 0]] * 3)
    np.testing.assert_allclose(m.point_data["velocity"][:, 0], [1, 2, 3])
    np.testing.assert_allclose(m.points[:, 0], [1.1, 1.2, 1.3])


def test_python_example_run_bending(tmp_path):
    """examples/python/run_bending.py at a tiny size: runs through the lammps module, writes a PNG."""
    script = ROOT / "examples" / "python" / "run_bending.py"
    png = tmp_path / "tiny.png"
    env = dict(os.environ, MPLBACKEND="Agg")
    r = subprocess.run([sys.executable, str(script), "--n", "5", "--tend", "0.02", "--chunks",
                        "4", "--out", str(png), "--no-progress"], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=120)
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
