"""Fuzzing the example decks: random single mutations of each deck at a small size (drop a line,
swap two arguments, replace a number by a random / negative / zero / huge value or by the text
'nan', duplicate a line), with a fixed seed and a bounded number of cases, each in a subprocess
with a timeout.

Allowed outcomes: a clean exit 0 (no ERROR line, no 'nan'/'inf' in the last thermo table), or a
non-zero exit (< 128) with an 'ERROR' line.  Failures: a signal (exit >= 128 or < 0), a
segmentation fault / abort, a hang (timeout) of a small run, a non-zero exit without an ERROR
line, an ERROR line with exit 0, or non-finite thermo output of a run that ended "cleanly".

A ``timer timeout`` in the wrapper deck stops a mutated run that became long (e.g. a huge step
count) cleanly; a mutation that creates a huge number of particles is counted as 'oversized'
(not a failure) when it times out.  The counts are printed (run with -s) and written to
``fuzz_summary.json`` in the pytest temporary folder.
"""

from __future__ import annotations

import json
import random
import re
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from conftest import EXAMPLES
from pfsph.io import error_lines, read_thermo
from pfsph.run import run

SEED = 20240611
NCASES = 60
TIMEOUT = 20.0

SMALL = {
    "rod1d": {"N": 30, "periods": 0.1},
    "cube_lowdisp": {"N": 4},
    "bending": {"n": 4, "tend": 0.005},
    "twisting": {"n": 4, "tend": 0.005},
    "punch": {"ny": 4, "tend": 2e-4},
    "tensile_cube": {"n": 4, "tend": 5e-4},
    "spinning_cube": {"n": 4, "tend": 0.005},
}

NUMBER = re.compile(r"(?<![\w.$])[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?(?![\w.])")


def _mutable_lines(lines):
    """Indices of command lines (not comments, blank lines or continuation lines)."""
    out = []
    for k, ln in enumerate(lines):
        s = ln.strip()
        if not s or s.startswith("#"):
            continue
        if k > 0 and lines[k - 1].rstrip().endswith("&"):
            continue
        if s.endswith("&"):
            continue
        out.append(k)
    return out


def mutate(text: str, rng: random.Random):
    lines = text.splitlines()
    idx = _mutable_lines(lines)
    kinds = ["drop", "swap", "number", "number", "number", "duplicate"]
    for _ in range(100):
        kind = rng.choice(kinds)
        k = rng.choice(idx)
        ln = lines[k]
        body, sep, comment = ln.partition(" #")
        words = body.split()
        if kind == "drop":
            new = lines[:k] + lines[k + 1 :]
            return kind, f"line {k + 1} dropped: {ln.strip()[:60]}", new
        if kind == "duplicate":
            new = lines[: k + 1] + [ln] + lines[k + 1 :]
            return kind, f"line {k + 1} duplicated: {ln.strip()[:60]}", new
        if kind == "swap":
            if len(words) < 3:
                continue
            i, j = rng.sample(range(1, len(words)), 2)
            words[i], words[j] = words[j], words[i]
            new = lines[:]
            new[k] = " ".join(words)
            return kind, f"line {k + 1} args {i}<->{j}: {new[k][:80]}", new
        if kind == "number":
            hits = list(NUMBER.finditer(body))
            if not hits:
                continue
            m = rng.choice(hits)
            repl = rng.choice(
                [
                    repr(round(rng.uniform(-10, 10), 3)),
                    "-" + m.group(0).lstrip("+-"),
                    "0",
                    "1e30",
                    "nan",
                    repr(rng.randint(2, 50)),
                ]
            )
            new = lines[:]
            new[k] = body[: m.start()] + repl + body[m.end() :]
            return kind, f"line {k + 1} {m.group(0)!r}->{repl!r}: {new[k].strip()[:80]}", new
    raise RuntimeError("no mutation found")


def _cases():
    rng = random.Random(SEED)
    names = sorted(SMALL)
    cases = []
    for n in range(NCASES):
        case = names[n % len(names)]
        text = (EXAMPLES / case / f"in.{case}").read_text()
        kind, what, lines = mutate(text, rng)
        cases.append((n, case, kind, what, "\n".join(lines) + "\n"))
    return cases


WRAPPER = "timer timeout {t}\ninclude in.mutated\n"


def _run(wd: Path, case: str, deck: str):
    wd.mkdir(parents=True, exist_ok=True)
    (wd / "in.mutated").write_text(deck)
    res = run(WRAPPER.format(t=int(TIMEOUT * 0.6)), vars=SMALL[case], cwd=wd, timeout=TIMEOUT, deck_name="in.wrapper")
    return res.returncode, res.output, res.timed_out


def classify(rc, out, timed_out):
    """('clean' | 'error' | 'oversized' | 'FAIL', reason)"""
    if timed_out:
        m = re.findall(r"Created (\d+) atoms", out)
        if m and int(m[-1]) > 20000:
            return "oversized", f"timeout with {m[-1]} atoms"
        if "Lattice spacing" in out and "Created" not in out:
            return "oversized", "timeout while creating atoms (tiny lattice spacing)"
        return "FAIL", "timeout (hang?)"
    errs = error_lines(out)
    rest = "\n".join(ln for ln in out.splitlines() if "MPI_Abort" not in ln)
    if rc < 0 or rc >= 128:
        return "FAIL", f"signal / exit status {rc}"
    if "Segmentation" in rest or "Abort" in rest:
        return "FAIL", "segfault / abort text"
    if rc != 0:
        return ("error", errs[0][:160]) if errs else ("FAIL", f"exit {rc} without an ERROR line")
    if errs:
        return "FAIL", "ERROR line but exit 0"
    tables = read_thermo(out)
    tail = out[out.rfind("Step") :] if "Step" in out else ""
    last = tail.split("Loop time")[0]
    if re.search(r"(?<![\w])[-+]?(nan|inf)(?![\w])", last, re.I):
        return "FAIL", "nan/inf in the final thermo output without an error"
    if tables:
        for name, col in tables[-1].items():
            if any(v != v or abs(v) == float("inf") for v in col):
                return "FAIL", f"non-finite {name} in the final thermo output"
    return "clean", ""


@pytest.fixture(scope="module")
def fuzz_results(tmp_path_factory):
    base = tmp_path_factory.mktemp("fuzz")
    cases = _cases()

    def one(c):
        n, case, kind, what, deck = c
        rc, out, to = _run(base / f"{n:03d}_{case}", case, deck)
        verdict, reason = classify(rc, out, to)
        return dict(
            n=n,
            case=case,
            kind=kind,
            mutation=what,
            rc=rc,
            verdict=verdict,
            reason=reason,
            tail=out[-1500:] if verdict == "FAIL" else "",
        )

    with ThreadPoolExecutor(2) as ex:
        res = list(ex.map(one, cases))
    counts = {"tried": len(res)}
    for v in ("clean", "error", "oversized", "FAIL"):
        counts[v] = sum(r["verdict"] == v for r in res)
    (base / "fuzz_summary.json").write_text(json.dumps({"seed": SEED, "counts": counts, "cases": res}, indent=1))
    print(
        f"\nfuzz (seed {SEED}): "
        + ", ".join(f"{k} {v}" for k, v in counts.items())
        + f"  [{base / 'fuzz_summary.json'}]"
    )
    for r in res:
        print(f"  {r['n']:3d} {r['case']:14s} {r['verdict']:9s} {r['mutation'][:70]:70s} {r['reason'][:90]}")
    return res


def test_mutations_are_deterministic():
    a, b = _cases(), _cases()
    assert [c[3] for c in a] == [c[3] for c in b]
    assert len(a) == NCASES
    assert len({c[2] for c in a}) == 4  # every kind of mutation occurs


@pytest.mark.slow  # fuzz_results: 60 runs, ~20 s
def test_fuzz_outcomes(fuzz_results):
    bad = [r for r in fuzz_results if r["verdict"] == "FAIL"]
    assert not bad, "\n\n".join(
        f"case {r['n']} ({r['case']}, {r['mutation']}): {r['reason']}\n{r['tail']}" for r in bad
    )
    # the fuzzing exercises both outcomes
    assert sum(r["verdict"] == "clean" for r in fuzz_results) >= 5
    assert sum(r["verdict"] == "error" for r in fuzz_results) >= 5
