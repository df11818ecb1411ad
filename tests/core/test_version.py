"""The version is written in one place, python/pfsph/__init__.py: the installed distribution's
metadata (pyproject.toml reads it with scikit-build-core's regex provider) and the CMake project
(CMakeLists.txt reads the same line) agree with it, and no other file repeats it."""

from __future__ import annotations

import re
from importlib import metadata

import pfsph
from conftest import ROOT


def test_version_written_once():
    assert re.fullmatch(r"\d+\.\d+\.\d+", pfsph.__version__)
    assert metadata.version("pfsph") == pfsph.__version__
    for name in ("pyproject.toml", "CMakeLists.txt"):
        assert pfsph.__version__ not in (ROOT / name).read_text(), f"{name} repeats the version"
    cmake = (ROOT / "CMakeLists.txt").read_text()
    assert "python/pfsph/__init__.py" in cmake and "project(pfsph VERSION ${PFSPH_VERSION}" in cmake
