"""pfsph.vtk without LAMMPS: hand-written dump files -> .vtu per frame + .pvd (ParaView)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

meshio = pytest.importorskip("meshio")

from pfsph.vtk import read_pvd  # noqa: E402


def test_raw_columns_vectors_and_many_files(tmp_path):
    """Unnamed c_s[k] columns, dx dy dz / vx vy vz vectors, one frame per file, the CLI."""

    def frame(step, shift):
        rows = "\n".join(f"{i} {i * 0.1 + shift} 0 0 {i * 1.5} {shift} 0 0 {i} 0 0" for i in (3, 1, 2))
        return (
            f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS ss ss ss\n"
            f"0 1\n0 1\n0 1\nITEM: ATOMS id x y z c_s[1] dx dy dz vx vy vz\n{rows}\n"
        )

    for k, step in enumerate((0, 10, 20)):
        (tmp_path / f"dump.{step}.txt").write_text(frame(step, 0.5 * k))
    files = sorted(tmp_path.glob("dump.*.txt"), key=lambda p: int(p.name.split(".")[1]))
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pfsph.vtk",
            *map(str, files),
            "-o",
            str(tmp_path / "out"),
            "--name",
            "raw",
            "--dt",
            "0.5",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    pvd = tmp_path / "out" / "raw.pvd"
    assert [t for t, _ in read_pvd(pvd)] == [0.0, 5.0, 10.0]
    m = meshio.read(tmp_path / "out" / "raw_0002.vtu")
    assert len(m.points) == 3
    np.testing.assert_allclose(m.point_data["id"], [1, 2, 3])
    np.testing.assert_allclose(m.point_data["c_s_1"], [1.5, 3.0, 4.5])
    np.testing.assert_allclose(m.point_data["displacement"], [[1, 0, 0]] * 3)
    np.testing.assert_allclose(m.point_data["velocity"][:, 0], [1, 2, 3])
    np.testing.assert_allclose(m.points[:, 0], [1.1, 1.2, 1.3])
