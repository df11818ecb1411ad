"""pfsph.io and pfsph.run without LAMMPS: the readers on hand-written files, the command line and
the environment of a run, the timeout."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

from pfsph import analysis, cases, io, vtk
from pfsph import run as prun

DUMP = """\
ITEM: TIMESTEP
10
ITEM: TIME
0.0025
ITEM: NUMBER OF ATOMS
3
ITEM: BOX BOUNDS xy xz yz ss ss ss
-1.0 2.0 0.5
-1.5 1.5 0.0
0.0 3.0 0.0
ITEM: ATOMS id type x y z c_s[1] c_s[2]
3 1 0.30000000000000004 0 0 -1e-300 7
1 1 0.1 0 0 2.5 8
2 1 0.2 0 0 nan 9
ITEM: TIMESTEP
20
ITEM: NUMBER OF ATOMS
0
ITEM: BOX BOUNDS ss ss ss
0 1
0 1
0 1
ITEM: ATOMS id x y z
"""

LOG = """\
LAMMPS (22 Jul 2025 - Update 4)
pfsph/integrate: scheme rk2, dt = 0.0001 (dt c_p/h = 0.3, dt c_p/dx = 0.39), kappa4 = 0.0625, kappa2 = 0.5 (sensor 0.01), angmom yes
pfsph/integrate: scheme verlet, dt = 0.0002 (dt c_p/h = 0.6, dt c_p/dx = 0.78), kappa4 = 0.03125, kappa2 = 0.3 (sensor difference 0.1), angmom yes, c_p = 36.7, h = 0.13
pfsph/integrate: stability: dt omega_max = 1.42, dt D4 rate = 0.73, largest stable cfl 0.854, D2 cap 0.54
Per MPI rank memory allocation (min/avg/max) = 4.5 | 4.75 | 5 Mbytes
   Step          Time          c_e[3]
         0   0              1.5
WARNING: a warning line of three words
         5   0.0005         1.25
Loop time of 0.125 on 2 procs for 5 steps with 125 atoms

99.5% CPU use with 2 MPI tasks x 1 OpenMP threads
   Step          Time
         5   0.0005
        10   0.001
Loop time of 0.25 on 2 procs for 5 steps with 125 atoms
ERROR: something went wrong (src/pair_pfsph.cpp:1)
"""


def test_dump_frames(tmp_path):
    p = tmp_path / "dump.txt"
    p.write_text(DUMP)
    frames = io.read_dump(p)
    assert [f.timestep for f in frames] == [10, 20]
    a, b = frames
    assert a.time == 0.0025 and b.time is None
    assert a.natoms == 3 and b.natoms == 0 and b.data.shape == (0, 4)
    np.testing.assert_array_equal(a.box, [[-1.0, 2.0], [-1.5, 1.5], [0.0, 3.0]])
    assert a.columns == ["id", "type", "x", "y", "z", "c_s[1]", "c_s[2]"]
    # numbers parse as Python's float(): bitwise, subnormals and nan included
    x = a.col("x")
    assert x[0] == float("0.30000000000000004") and x[0] != 0.3
    assert a.col("c_s[1]")[0] == -1e-300 and np.isnan(a.col("c_s[1]")[2])
    np.testing.assert_array_equal(a.cols("c_s["), a.data[:, 5:7])
    s = a.sorted()
    np.testing.assert_array_equal(s.col("id"), [1, 2, 3])
    np.testing.assert_array_equal(s.col("c_s[2]"), [8, 9, 7])
    assert list(s.as_dict()) == a.columns and s.as_dict()["x"][0] == 0.1
    # the compatibility names read the same frames
    assert vtk.read_frames is io.read_frames and vtk.Frame is io.Frame
    assert [(st, c) for st, c, _ in cases.read_dump_frames(p)] == [(10, a.columns), (20, b.columns)]
    step, cols = analysis.read_dump(p)[0]
    assert step == 10 and cols["id"].tolist() == [1, 2, 3]


def test_dump_errors(tmp_path):
    p = tmp_path / "bad.txt"
    p.write_text(DUMP.replace("ITEM: NUMBER OF ATOMS\n3", "ITEM: NUMBER OF ATOMZ\n3"))
    with pytest.raises(ValueError, match="unexpected line"):
        io.read_dump(p)
    p.write_text(DUMP.replace("1 1 0.1 0 0 2.5 8\n", "1 1 0.1 0 0 2.5\n"))
    with pytest.raises(ValueError, match="values for 3 atoms"):
        io.read_dump(p)


def test_history(tmp_path):
    p = tmp_path / "h.dat"
    p.write_text("# Time-averaged data for fix h\n# TimeStep v_t v_e\n0 0 1.5\n")
    h = io.read_history(p)
    assert h.shape == (1, 3) and h[0, 2] == 1.5
    p.write_text(p.read_text() + "10 0.001 1.25\n")
    assert io.read_history(p).shape == (2, 3)
    assert cases.read_history is io.read_history and analysis.read_history is io.read_history


def test_thermo_and_log(tmp_path):
    tables = io.read_thermo(LOG)
    assert len(tables) == 2
    assert tables[0]["Step"].tolist() == [0, 5] and tables[0]["c_e[3]"].tolist() == [1.5, 1.25]
    assert list(tables[1]) == ["Step", "Time"] and tables[1]["Step"].tolist() == [5, 10]
    assert io.last_thermo(LOG) == {"Step": 10.0, "Time": 0.001}
    assert io.last_thermo("no table") == {}
    assert io.error_lines(LOG) == ["ERROR: something went wrong (src/pair_pfsph.cpp:1)"]
    assert io.loops(LOG) == [io.Loop(0.125, 2, 5, 125), io.Loop(0.25, 2, 5, 125)]
    log = tmp_path / "log.lammps"
    log.write_text(LOG)
    assert io.read_thermo(log)[1]["Step"].tolist() == [5, 10]  # a Path is read
    rec = io.parse_log(log)
    assert rec["lammps_version"] == "22 Jul 2025 - Update 4"
    assert (rec["loop_time"], rec["nprocs"], rec["steps"], rec["atoms"]) == (0.25, 2, 5, 125)
    assert rec["cpu_use"] == 0.995 and rec["loop_cpu"] == 0.25 * 0.995
    assert rec["memory_mb"] == [4.5, 4.75, 5.0]
    # the last settings line is the one in force (an older log without the sensor form reads as peak)
    assert rec["pfsph"] == {
        "scheme": "verlet",
        "dt": 2e-4,
        "dt_cp_h": 0.6,
        "dt_cp_dx": 0.78,
        "kappa4": 0.03125,
        "kappa2": 0.3,
        "sensor_form": "difference",
        "sensor": 0.1,
        "angmom": "yes",
        "dt_omega_max": 1.42,
        "dt_d4_rate": 0.73,
        "max_stable_cfl": 0.854,
        "d2_cap": 0.54,
    }
    log.write_text(LOG.split("pfsph/integrate: scheme verlet")[0])
    assert io.parse_log(log)["pfsph"]["sensor_form"] == "peak"
    # with kappa2 0 the line says the sensor is off
    log.write_text(LOG.replace("kappa2 = 0.3 (sensor difference 0.1)", "kappa2 = 0 (off)"))
    off = io.parse_log(log)["pfsph"]
    assert off["kappa2"] == 0.0 and off["sensor"] is None and off["sensor_form"] is None and off["angmom"] == "yes"
    # kappa4 0 is "(off)" too, and a kappaj between kappa4 and kappa2 is read past
    log.write_text(LOG.replace("kappa4 = 0.03125, kappa2 = 0.3", "kappa4 = 0 (off), kappaj = 0.01, kappa2 = 0.3"))
    k4 = io.parse_log(log)["pfsph"]
    assert (
        k4["kappa4"] == 0.0 and k4["kappa2"] == 0.3 and k4["sensor_form"] == "difference" and k4["scheme"] == "verlet"
    )
    assert rec["error"].startswith("ERROR: something")


def test_command_line(tmp_path):
    venv = tmp_path / "venv"
    assert prun.bin_dir() == prun.lmp_path().parent == Path(sys.executable).parent
    assert prun.lmp_path(venv) == venv / "bin" / "lmp"
    cmd = prun.command(
        "in.x", np=2, vars={"n": 5, "tend": 0.1}, args=["-sf", "opt"], screen="none", omp_threads=2, venv=venv
    )
    assert cmd == [
        str(venv / "bin" / "mpirun"),
        "-np",
        "2",
        str(venv / "bin" / "lmp"),
        "-in",
        "in.x",
        "-log",
        "none",
        "-screen",
        "none",
        "-nocite",
        "-var",
        "n",
        "5",
        "-var",
        "tend",
        "0.1",
        "-sf",
        "omp",
        "-pk",
        "omp",
        "2",
        "-sf",
        "opt",
    ]
    assert prun.command(None, log=None, nocite=False, lmp="/x/lmp") == ["/x/lmp"]


def _env_of(**kw) -> dict:
    res = prun.run(None, lmp="/usr/bin/env", log=None, nocite=False, timeout=30, **kw)
    assert res.returncode == 0, res.output
    return dict(ln.split("=", 1) for ln in res.output.splitlines() if "=" in ln)


def test_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "7")
    monkeypatch.delenv("MPIR_CVAR_CH4_PROGRESS_THROTTLE", raising=False)
    env = _env_of(cwd=tmp_path)
    assert env["MPIR_CVAR_CH4_PROGRESS_THROTTLE"] == "1"
    assert env["OMP_NUM_THREADS"] == "7"  # the environment's own setting wins
    assert _env_of(cwd=tmp_path, env=prun.MPI_ENV)["OMP_NUM_THREADS"] == "1"
    pinned = prun.Pinned("md5", "src", "copy", "/usr/bin/env", {"LAMMPS_PLUGIN_PATH": "/pinned"})
    res = prun.run(None, pinned=pinned, log=None, nocite=False, cwd=tmp_path, env={"OMP_NUM_THREADS": "3"}, timeout=30)
    env = dict(ln.split("=", 1) for ln in res.output.splitlines() if "=" in ln)
    assert env["LAMMPS_PLUGIN_PATH"] == "/pinned" and env["OMP_NUM_THREADS"] == "3"
    assert res.cmd == ["/usr/bin/env"] and res.cwd == tmp_path


def test_deck_text_and_timeout(tmp_path):
    res = prun.run("print hello\n", lmp="/bin/cat", log=None, nocite=False, cwd=tmp_path, deck_name="in.t")
    assert (tmp_path / "in.t").read_text() == "print hello\n"
    assert res.cmd == ["/bin/cat", "-in", str(tmp_path / "in.t")] and res.returncode != 0  # cat: no '-in'
    with pytest.raises(FileNotFoundError):
        prun.run(tmp_path / "no_such_deck", lmp="/bin/true")
    # the whole process group goes: a shell and its child sleep
    res = prun.run(
        None,
        lmp="/bin/sh",
        log=None,
        nocite=False,
        args=["-c", "sleep 30 & sleep 30; echo never"],
        cwd=tmp_path,
        timeout=0.5,
    )
    assert res.timed_out and res.returncode is None and "never" not in res.output and res.wall < 10
    rc, out = res
    assert rc is None and out == res.output
    assert os.path.isdir(prun.run(None, lmp="/bin/true", log=None, nocite=False).cwd)  # a fresh folder


def test_frames_after_step_0_and_generic_phases(tmp_path):
    p = tmp_path / "dump.txt"
    p.write_text(DUMP)
    later = list(cases.later_frames([p, p]))
    assert [f.timestep for f in later] == [10, 20, 10, 20]
    np.testing.assert_array_equal(later[0].take(["c_s[2]", "id"]), [[7, 3], [8, 1], [9, 2]])
    errs = [
        {"phase": 0.125, "e_v": 1, "e_P": 2},
        {"phase": 0.25, "e_v": 3, "e_P": 4},
        {"phase": 0.375 + 1e-9, "e_v": 5, "e_P": 6},
    ]
    assert cases.generic_phase_errors(errs) == {"e_v_T8": 1.0, "e_P_T8": 2.0, "e_v_3T8": 5.0, "e_P_3T8": 6.0}


def test_a_parent_that_imported_lammps_does_not_make_its_children_load_the_plugin_twice(monkeypatch):
    """The lammps wheel's launcher puts pfsph's plugin folder in front of LAMMPS_PLUGIN_PATH;
    a parent that imported lammps has it there already (lammps.executable sets it in os.environ),
    and a child would load the plugin twice.  pfsph.run leaves it to the launcher."""
    import pfsph

    monkeypatch.setenv("LAMMPS_PLUGIN_PATH", pfsph.plugin_dir() + os.pathsep + "/elsewhere")
    r = prun.run("print hello\n", timeout=120)
    assert r.returncode == 0, r.output[-2000:]
    assert r.output.count("Loaded 1 plugins") == 1, r.output[:3000]
