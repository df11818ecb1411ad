"""Convert LAMMPS ``dump custom`` text files to ParaView files: one ``.vtu`` per frame and a
``.pvd`` time series.

    python -m pfsph.vtk dump.bending [dump.* ...] [-o outdir] [--name NAME] [--dt DT]

Every frame of every file becomes ``<outdir>/<name>_<NNNN>.vtu`` (particles as VTK vertex cells,
points from ``x y z``, else ``xu yu zu``, else ``xs ys zs`` scaled with the box); every other
column is point data under its column name (``c_s[1]`` and the like are kept verbatim, with
``[``/``]`` replaced by ``_`` so that ParaView's calculator can use them).  If the columns
``dx dy dz`` exist a vector ``displacement`` is added, and likewise ``velocity`` from
``vx vy vz``, ``force`` from ``fx fy fz``.  ``<outdir>/<name>.pvd`` lists the frames in order of
timestep (the ``timestep`` attribute is the step number, or step * dt with ``--dt``).

Needs ``meshio`` (the ``plot`` extra: ``pip install pfsph[plot]``).
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Union
from xml.sax.saxutils import quoteattr

import numpy as np

from .io import Frame, read_frames  # re-exported: pfsph.vtk.Frame / read_frames are pfsph.io's

__all__ = ["Frame", "read_frames", "convert", "frame_to_mesh", "write_pvd", "read_pvd", "main"]

PathLike = Union[str, os.PathLike]

#: vectors assembled from three scalar columns when all three are present
VECTORS = (
    ("displacement", ("dx", "dy", "dz")),
    ("velocity", ("vx", "vy", "vz")),
    ("force", ("fx", "fy", "fz")),
)

#: position columns, in order of preference
POSITIONS = (("x", "y", "z"), ("xu", "yu", "zu"), ("xs", "ys", "zs"), ("xsu", "ysu", "zsu"))


def _field_name(col: str) -> str:
    """A ParaView-friendly array name: c_s[1] -> c_s_1, f_PFSPH_STATE[3] -> f_PFSPH_STATE_3."""
    return re.sub(r"[\[\]]+", "_", col).strip("_") or col


def frame_to_mesh(frame: Frame):
    """A ``meshio.Mesh`` of one frame: vertex cells, every non-position column as point data."""
    import meshio

    cols = frame.columns
    idx = {c: k for k, c in enumerate(cols)}
    order = np.argsort(frame.data[:, idx["id"]], kind="stable") if "id" in idx else np.arange(len(frame.data))
    data = frame.data[order]
    pos_cols = next((p for p in POSITIONS if all(c in idx for c in p)), None)
    n = len(data)
    if pos_cols is None:
        raise ValueError(f"dump has no position columns (x y z / xu yu zu / xs ys zs): {cols}")
    points = np.column_stack([data[:, idx[c]] for c in pos_cols])
    if pos_cols[0].startswith("xs"):
        lo, hi = frame.box[:, 0], frame.box[:, 1]
        points = lo + points * (hi - lo)
    point_data = {}
    for c in cols:
        if c in pos_cols:
            continue
        arr = data[:, idx[c]]
        if c in ("id", "type", "mol", "proc", "procp1"):
            arr = arr.astype(np.int64)
        point_data[_field_name(c)] = arr
    for name, comps in VECTORS:
        if all(c in idx for c in comps) and name not in point_data:
            point_data[name] = np.column_stack([data[:, idx[c]] for c in comps])
    cells = [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))]
    return meshio.Mesh(points, cells, point_data=point_data)


def write_pvd(path: PathLike, entries: Sequence[tuple]) -> Path:
    """Write a ParaView collection: entries are (time, file path) pairs; paths are written
    relative to the .pvd's folder."""
    path = Path(path)
    base = path.parent
    out = [
        '<?xml version="1.0"?>',
        '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
        "  <Collection>",
    ]
    for t, f in entries:
        rel = os.path.relpath(Path(f), base)
        out.append(f'    <DataSet timestep={quoteattr(repr(float(t)))} group="" part="0" file={quoteattr(rel)}/>')
    out += ["  </Collection>", "</VTKFile>", ""]
    path.write_text("\n".join(out))
    return path


def read_pvd(path: PathLike) -> list[tuple]:
    """The (time, file) entries of a ParaView collection, in file order (files as written,
    relative to the .pvd's folder)."""
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def convert(
    files: PathLike | Sequence[PathLike],
    outdir: PathLike | None = None,
    name: str | None = None,
    dt: float | None = None,
    binary: bool = True,
) -> list[Path]:
    """Convert dump files to ``<outdir>/<name>_NNNN.vtu`` (frames sorted by timestep, duplicates
    of a timestep kept once) and ``<outdir>/<name>.pvd``.  ``outdir`` defaults to the folder of
    the first file, ``name`` to its file name with dots replaced by ``_``.  ``dt`` scales the
    .pvd time (step * dt).  Returns the .vtu paths in order, followed by the .pvd path."""
    import meshio

    if isinstance(files, (str, os.PathLike)):
        files = [files]
    files = [Path(f) for f in files]
    if not files:
        raise ValueError("convert: no dump files given")
    outdir = Path(outdir) if outdir is not None else files[0].resolve().parent
    outdir.mkdir(parents=True, exist_ok=True)
    if name is None:
        name = (
            files[0].name.replace(".", "_")
            if len(files) == 1
            else re.sub(r"[._]*\d*$", "", files[0].name.split(".")[0]) or "dump"
        )
    frames = {}
    for f in files:
        for fr in read_frames(f):
            frames.setdefault(fr.timestep, (f, fr))
    if not frames:
        raise ValueError(f"convert: no frames in {', '.join(map(str, files))}")
    width = max(4, len(str(len(frames) - 1)))
    written: list[Path] = []
    entries = []
    for k, step in enumerate(sorted(frames)):
        _, fr = frames[step]
        vtu = outdir / f"{name}_{k:0{width}d}.vtu"
        meshio.write(vtu, frame_to_mesh(fr), file_format="vtu", binary=binary)
        written.append(vtu)
        entries.append((step * dt if dt else step, vtu))
    written.append(write_pvd(outdir / f"{name}.pvd", entries))
    return written


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m pfsph.vtk",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("files", nargs="+", help="LAMMPS dump custom text files")
    ap.add_argument("-o", "--outdir", default=None, help="output folder (default: the dump's)")
    ap.add_argument("--name", default=None, help="base name of the .vtu/.pvd files")
    ap.add_argument("--dt", type=float, default=None, help="time step: .pvd times = step * dt")
    ap.add_argument("--ascii", action="store_true", help="ASCII .vtu (default: binary)")
    a = ap.parse_args(argv)
    paths = convert(a.files, a.outdir, name=a.name, dt=a.dt, binary=not a.ascii)
    print(f"wrote {len(paths) - 1} .vtu frames and {paths[-1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
