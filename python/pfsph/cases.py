"""Exact solutions and error measures of the verification cases (docs/theory.md §12).

Used by the example analysis scripts, the benchmarks and the tests, so that all of them measure
the same thing.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .io import Frame, read_frames, read_history  # noqa: F401  (read_history: kept for pfsph.cases users)

# ------------------------------------------------------------------------------------ 1D rod


@dataclass(frozen=True)
class Rod:
    """Clamped-free rod with a uniform initial velocity v0 (docs/theory.md (70)-(72))."""

    L: float = 1.0
    v0: float = 5.0
    E: float = 200e9
    rho: float = 8000.0

    @property
    def c(self) -> float:
        return math.sqrt(self.E / self.rho)

    @property
    def period(self) -> float:
        return 4.0 * self.L / self.c

    def tip(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Exact tip displacement (triangle wave) and velocity (square wave)."""
        s = np.mod(t, self.period)
        tc = self.L / self.c
        u = np.where(s < tc, self.v0 * s, np.where(s < 3 * tc, self.v0 * (2 * tc - s), self.v0 * (s - 4 * tc)))
        v = np.where(s < tc, self.v0, np.where(s < 3 * tc, -self.v0, self.v0))
        return u, v


def rod_errors(t: np.ndarray, u: np.ndarray, v: np.ndarray, rod: Rod = Rod()) -> dict:
    """RMS tip-u error (fraction of the amplitude v0 L / c), velocity overshoot above v0
    (fraction of v0), relative period error from the upward zero crossings of u."""
    ue, _ = rod.tip(t)
    amp = rod.v0 * rod.L / rod.c
    rms = float(np.sqrt(np.mean((u - ue) ** 2)) / amp)
    overshoot = float((np.max(np.abs(v)) - rod.v0) / rod.v0)
    T = rod.period
    zc = [
        t[i] - u[i] * (t[i + 1] - t[i]) / (u[i + 1] - u[i])
        for i in range(len(u) - 1)
        if u[i] < 0.0 <= u[i + 1] and t[i] > 0.5 * T
    ]
    period = float(np.mean(np.diff(zc))) if len(zc) > 1 else float("nan")
    return {"rms": rms, "overshoot": overshoot, "period_error": (period - T) / T}


# ------------------------------------------------------------------------ low-dispersion cube


@dataclass(frozen=True)
class LowDispersionCube:
    """Standing wave in [0,1]^3 with symmetry at 0 and skew-symmetry at 1 (docs/theory.md (73)-(74))."""

    E: float = 17e6
    nu: float = 0.45
    rho: float = 1100.0
    U0: float = 5e-4

    @property
    def lam(self) -> float:
        return self.E * self.nu / ((1 + self.nu) * (1 - 2 * self.nu))

    @property
    def mu(self) -> float:
        return self.E / (2 * (1 + self.nu))

    @property
    def cd(self) -> float:
        return math.sqrt((self.lam + 2 * self.mu) / self.rho)

    @property
    def omega(self) -> float:
        return math.sqrt(3.0) / 2.0 * math.pi * self.cd

    @property
    def period(self) -> float:
        return 2 * math.pi / self.omega

    def exact(self, X: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Velocity (n, 3) and first Piola-Kirchhoff stress (n, 3, 3) of linear elastodynamics."""
        a = math.pi / 2
        x, y, z = X.T
        s, c = np.sin, np.cos
        shape = np.stack(
            [s(a * x) * c(a * y) * c(a * z), c(a * x) * s(a * y) * c(a * z), c(a * x) * c(a * y) * s(a * z)], axis=1
        )
        v = -self.U0 * self.omega * math.sin(self.omega * t) * shape
        g = np.zeros((len(x), 3, 3))
        g[:, 0, 0] = g[:, 1, 1] = g[:, 2, 2] = a * c(a * x) * c(a * y) * c(a * z)
        g[:, 0, 1] = g[:, 1, 0] = -a * s(a * x) * s(a * y) * c(a * z)
        g[:, 0, 2] = g[:, 2, 0] = -a * s(a * x) * c(a * y) * s(a * z)
        g[:, 1, 2] = g[:, 2, 1] = -a * c(a * x) * s(a * y) * s(a * z)
        g *= self.U0 * math.cos(self.omega * t)
        tr = np.trace(g, axis1=1, axis2=2)
        P = self.lam * tr[:, None, None] * np.eye(3) + self.mu * (g + g.transpose(0, 2, 1))
        return v, P

    def step_size(self, n: int, cfl: float = 0.3, hratio: float = 1.3) -> tuple[int, float]:
        """Steps per T/8 and the step that lands exactly on T/8 (as in.cube_lowdisp)."""
        dx = 1.0 / (n - 1)
        n8 = math.ceil((self.period / 8) / (cfl * hratio * dx / self.cd))
        return n8, (self.period / 8) / n8

    def errors(self, X: np.ndarray, V: np.ndarray, v: np.ndarray, P: np.ndarray, t: float) -> tuple[float, float]:
        """Relative L2 errors of velocity and stress: sqrt(sum V |e|^2 / sum V) / amplitude, the
        amplitude being the largest exact |v| (Frobenius |P|) over the particles and over time.
        The exact v is sin(wt) and P is cos(wt) times a fixed field, so the amplitudes are the
        exact fields at t = T/4 and t = 0; dividing by the value at t instead would blow up where
        it vanishes (P at T/4, v at T/2)."""
        ve, Pe = self.exact(X, t)
        v_amp = np.max(np.linalg.norm(self.exact(X, 0.25 * self.period)[0], axis=1))
        P_amp = np.max(np.linalg.norm(self.exact(X, 0.0)[1], axis=(1, 2)))
        ev = math.sqrt(np.sum(V * np.sum((v - ve) ** 2, axis=1)) / V.sum()) / v_amp
        eP = math.sqrt(np.sum(V * np.sum((P - Pe) ** 2, axis=(1, 2))) / V.sum()) / P_amp
        return ev, eP


def read_dump_frames(path: str | Path) -> Iterable[tuple[int, list[str], np.ndarray]]:
    """Frames (step, column names, data) of a text dump file: a compatibility name for
    :func:`pfsph.io.read_frames`, which gives the frames as :class:`pfsph.io.Frame`."""
    for fr in read_frames(path):
        yield fr.timestep, fr.columns, fr.data


def later_frames(files: Iterable[str | Path]) -> Iterator[Frame]:
    """The frames after step 0 of the dump files, file by file."""
    for f in files:
        yield from (fr for fr in read_frames(f) if fr.timestep != 0)


def generic_phase_errors(errs: Iterable[dict]) -> dict:
    """{e_v_T8, e_P_T8, e_v_3T8, e_P_3T8}: the errors of cube_errors_from_dumps() at the generic
    phases T/8 and 3T/8 (docs/theory.md (74)), those of them that were dumped."""
    out = {}
    for r in errs:
        for ph, tag in ((0.125, "T8"), (0.375, "3T8")):
            if abs(r["phase"] - ph) < 1e-6:
                out[f"e_v_{tag}"], out[f"e_P_{tag}"] = float(r["e_v"]), float(r["e_P"])
    return out


def cube_errors_from_dumps(
    files: Iterable[str | Path], n: int, cfl: float = 0.3, cube: LowDispersionCube = LowDispersionCube()
) -> list[dict]:
    """Errors at every dumped time except t = 0, for dumps written by in.cube_lowdisp."""
    _, dt = cube.step_size(n, cfl)
    out = []
    for fr in later_frames(files):
        P = fr.take([f"P{a}{b}" for a in "xyz" for b in "xyz"]).reshape(-1, 3, 3)
        t = fr.timestep * dt
        ev, eP = cube.errors(fr.take(["X", "Y", "Z"]), fr.col("V"), fr.take(["vx", "vy", "vz"]), P, t)
        out.append({"step": fr.timestep, "phase": t / cube.period, "e_v": ev, "e_P": eP})
    return sorted(out, key=lambda r: r["step"])


# ------------------------------------------------------------------- example decks, test size

#: the -var overrides that run every example deck (examples/<case>/in.<case>) at the reduced
#: size of its smoke test (tests/cases/test_examples.py; benchmarks/bitwise.py fingerprints them)
EXAMPLE_SIZES = {
    "rod1d": {"N": 50, "periods": 1},
    "cube_lowdisp": {"N": 5},
    "bending": {"n": 5, "tend": 0.05},
    "twisting": {"n": 5, "tend": 0.02},
    "punch": {"ny": 5, "tend": 1e-4},
    "tensile_cube": {"n": 5, "tend": 1e-3},
    "spinning_cube": {"n": 5, "tend": 0.02},
    "cantilever": {"n": 3, "periods": 0.3},
    "bouncing": {"n": 4, "tend": 0.3},
    "large": {"n": 5, "tend": 0.01},
}

#: the classical baseline the examples are compared with: displacement formulation, velocity
#: Verlet, no dissipation
BASELINE = {"formulation": "disp", "scheme": "verlet", "kappa4": 0}
