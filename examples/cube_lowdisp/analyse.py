"""Errors of the low-dispersion cube against the exact solution (formulation.md §9.2, §C5).

    python analyse.py PREFIX N      -> prints e_v, e_P at T/8 and 3T/8
Relative L2 errors: e_v = sqrt(sum V |v - v_ex|^2 / sum V) / max |v_ex|, e_P likewise (Frobenius).
"""
from __future__ import annotations

import glob
import math
import sys

import numpy as np

E, NU, RHO, U0 = 17e6, 0.45, 1100.0, 5e-4
LAM = E * NU / ((1 + NU) * (1 - 2 * NU))
MU = E / (2 * (1 + NU))
CD = math.sqrt((LAM + 2 * MU) / RHO)
W = math.sqrt(3) / 2 * math.pi * CD
T = 2 * math.pi / W
A = math.pi / 2


def read_dump(fn: str) -> tuple[int, np.ndarray, list[str]]:
    with open(fn) as f:
        lines = f.readlines()
    step = int(lines[1])
    cols = lines[8].split()[2:]
    data = np.loadtxt(lines[9:])
    return step, data, cols


def exact(X: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    x, y, z = X.T
    s, c = np.sin, np.cos
    shape = np.stack([s(A * x) * c(A * y) * c(A * z), c(A * x) * s(A * y) * c(A * z),
                      c(A * x) * c(A * y) * s(A * z)], axis=1)
    v = -U0 * W * math.sin(W * t) * shape
    g = np.zeros((len(x), 3, 3))
    ccc = c(A * x) * c(A * y) * c(A * z)
    g[:, 0, 0] = g[:, 1, 1] = g[:, 2, 2] = A * ccc
    g[:, 0, 1] = g[:, 1, 0] = -A * s(A * x) * s(A * y) * c(A * z)
    g[:, 0, 2] = g[:, 2, 0] = -A * s(A * x) * c(A * y) * s(A * z)
    g[:, 1, 2] = g[:, 2, 1] = -A * c(A * x) * s(A * y) * s(A * z)
    g *= U0 * math.cos(W * t)
    eps = 0.5 * (g + g.transpose(0, 2, 1))
    P = LAM * np.trace(eps, axis1=1, axis2=2)[:, None, None] * np.eye(3) + 2 * MU * eps
    return v, P


def errors(prefix: str, dt_of_step) -> list[tuple[float, float, float]]:
    out = []
    for fn in sorted(glob.glob(f"{prefix}.*.dump"), key=lambda f: int(f.split(".")[-2])):
        step, d, cols = read_dump(fn)
        t = dt_of_step(step)
        if step == 0:
            continue
        X, V = d[:, 1:4], d[:, 4]
        v = d[:, 5:8]
        P = d[:, 8:17].reshape(-1, 3, 3)
        ve, Pe = exact(X, t)
        ev = math.sqrt(np.sum(V * np.sum((v - ve) ** 2, axis=1)) / V.sum()) / np.max(np.linalg.norm(ve, axis=1))
        eP = math.sqrt(np.sum(V * np.sum((P - Pe) ** 2, axis=(1, 2))) / V.sum()) / np.max(
            np.linalg.norm(Pe, axis=(1, 2)))
        out.append((t / T, ev, eP))
    return out


def main() -> None:
    prefix, n = sys.argv[1], int(sys.argv[2])
    cfl = float(sys.argv[3]) if len(sys.argv) > 3 else 0.3
    dx = 1.0 / (n - 1)
    n8 = math.ceil((T / 8) / (cfl * 1.3 * dx / CD))
    dt = (T / 8) / n8
    for ph, ev, eP in errors(prefix, lambda s: s * dt):
        print(f"t/T = {ph:.4f}  e_v = {ev:.4e}  e_P = {eP:.4e}")


if __name__ == "__main__":
    main()
