"""The manual in docs/ documents exactly the keywords the code accepts.

Every style page marks its keyword list with an HTML comment followed by a Markdown table
(or by the sentence "This style has no keywords."):

    <!-- keywords: fix pfsph/integrate -->
    | keyword | value | default | meaning |
    |---|---|---|---|
    | `scheme` | `rk2`, `rk3` or `verlet` | `rk2` | ... |

* keyword cell: every `backticked` token is a keyword;
* value cell: every `backticked` token is a literal value the keyword accepts (numbers and other
  free values are written in italics, without backticks);
* default cell: the first `backticked` token is the default for a pF neo-Hookean body without
  mirror planes (checked for the keywords in DEFAULT_CHECKS).

The checks:

1. static: the set of documented keywords (and of literal values per keyword) equals the set of
   string literals that the argument parsing in src/*.cpp compares the keyword (value)
   variables with.  Every comparison with a string literal in a parsing function must be
   classified here (keyword, value or positional), so new parsing code cannot slip past;
2. generated keywords (compute pfsph/atom ``dx``, ``Fxy``, ``Pzz``; pfsph/set ``Fxy``) are built
   from characters, not literals: every short candidate over the characters the parser uses is
   run through LAMMPS in-process, and the accepted ones must be documented;
3. dynamic: the Examples block of every page runs; every documented keyword occurs in it; every
   documented literal value is accepted when substituted into an example; an undocumented
   keyword is rejected with an error that names it;
4. the documented defaults of pair_style pfsph and fix pfsph/integrate are the ones the log of a
   run reports; the shipped material files use only documented keys.

The test fails when a keyword is added to (or removed from) the code but not the manual, or
the other way round.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field
from pathlib import Path

import pytest

import pfsph  # noqa: F401  (preloads the mpich wheel's libmpi before lammps is imported)

from lammps import lammps

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
SRC = ROOT / "src"
POTENTIALS = ROOT / "potentials"


def src_file(name: str) -> Path:
    """A source file of src/ by its file name (whatever sub-folder holds it)."""
    found = sorted(SRC.rglob(name))
    assert len(found) == 1, f"src/**/{name}: found {found}"
    return found[0]


# --------------------------------------------------------------------------- base decks

BASE3D = """
units           si
dimension       3
boundary        s s s
atom_modify     map array
lattice         sc 0.1
region          body block 0 0.4 0 0.4 0 0.4 units box
create_box      1 body
create_atoms    1 region body
mass            1 1.0
region          base block INF INF INF INF INF 0.05 units box
region          top block INF INF INF INF 0.35 INF units box
group           base region base
group           top region top
"""
PAIR = """
pair_style      pfsph
pair_coeff      * * neohookean rho 1000 E 1e6 nu 0.3
neighbor        0.02 bin
"""
DX = 0.1  # the lattice spacing of BASE3D (reference volume 1 / 1000 = DX^3)


# --------------------------------------------------------------------------- the manual


@dataclass
class Row:
    keywords: list[str]
    values: set[str]
    default: str | None


@dataclass
class Table:
    name: str
    page: str
    rows: list[Row] = field(default_factory=list)

    @property
    def keywords(self) -> set[str]:
        return {k for r in self.rows for k in r.keywords}

    def values(self, keyword: str) -> set[str]:
        return {v for r in self.rows if keyword in r.keywords for v in r.values}

    def default(self, keyword: str) -> str | None:
        for r in self.rows:
            if keyword in r.keywords:
                return r.default
        return None


MARKER = re.compile(r"^<!--\s*keywords:\s*(.+?)\s*-->\s*$")
TICKS = re.compile(r"`([^`]+)`")


def _cells(line: str) -> list[str]:
    line = line.strip().replace("\\|", "\x00")
    assert line.startswith("|") and line.endswith("|"), line
    return [c.replace("\x00", "|").strip() for c in line[1:-1].split("|")]


def parse_tables(page: str) -> dict[str, Table]:
    """All marked keyword tables of a docs page, by marker name."""
    lines = (DOCS / page).read_text().splitlines()
    tables: dict[str, Table] = {}
    for i, line in enumerate(lines):
        m = MARKER.match(line)
        if not m:
            continue
        name = m.group(1)
        assert name not in tables, f"{page}: marker {name!r} used twice"
        t = Table(name, page)
        j = i + 1
        while j < len(lines) and not lines[j].strip():
            j += 1
        if j < len(lines) and lines[j].lstrip().startswith("|"):
            header = [c.lower() for c in _cells(lines[j])]
            assert len(header) >= 3 and header[1] == "value" and header[2] == "default", (
                f"{page}: table {name!r} must have the columns keyword | value | default | ...; got {header}"
            )
            j += 2  # header and separator
            while j < len(lines) and lines[j].lstrip().startswith("|"):
                cells = _cells(lines[j])
                kws = TICKS.findall(cells[0])
                assert kws, f"{page}: a row of table {name!r} has no `keyword`: {lines[j]}"
                deflt = TICKS.findall(cells[2])
                t.rows.append(Row(kws, set(TICKS.findall(cells[1])), deflt[0] if deflt else None))
                j += 1
        else:
            text = lines[j] if j < len(lines) else ""
            assert "no keywords" in text.lower(), (
                f"{page}: marker {name!r} is followed neither by a table nor by 'This style has no keywords.'"
            )
        tables[name] = t
    return tables


def examples(page: str) -> list[str]:
    """The command lines of the first code block of the page's Examples section."""
    text = (DOCS / page).read_text()
    m = re.search(r"^## Examples\s*$(.*?)^## ", text, re.M | re.S)
    assert m, f"{page}: no '## Examples' section"
    block = re.search(r"^```[^\n]*\n(.*?)^```", m.group(1), re.M | re.S)
    assert block, f"{page}: the Examples section has no code block"
    return [ln.strip() for ln in block.group(1).splitlines() if ln.strip() and not ln.lstrip().startswith("#")]


# --------------------------------------------------------------------------- the C++ parsing


def _literal_end(code: str, i: int) -> int:
    """Index just past the string or char literal that opens at code[i] (escapes skipped)."""
    j, n = i + 1, len(code)
    while j < n and code[j] != code[i]:
        j += 2 if code[j] == "\\" else 1
    return j + 1


def _mask_comments(code: str) -> str:
    """The code with comments replaced by spaces (string and char literals kept)."""
    out, i, n = [], 0, len(code)
    while i < n:
        c = code[i]
        if c in "\"'":
            j = _literal_end(code, i)
            out.append(code[i:j])
            i = j
        elif code.startswith("//", i):
            j = code.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif code.startswith("/*", i):
            j = code.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", code[i:j]))
            i = j
        else:
            out.append(c)
            i += 1
    return "".join(out)


def _block(code: str, start: int) -> tuple[int, int]:
    """Span of the brace block that opens at the first '{' at or after start (literals skipped)."""
    i, n, depth, open_at = start, len(code), 0, -1
    while i < n:
        c = code[i]
        if c in "\"'":
            i = _literal_end(code, i)
            continue
        if c == "{":
            if depth == 0 and open_at < 0:
                open_at = i
            depth += 1
        elif c == "}":
            depth -= 1
            if depth == 0 and open_at >= 0:
                return open_at, i + 1
        i += 1
    raise AssertionError("unbalanced braces")


def function_body(path: Path, signature: str) -> str:
    code = _mask_comments(path.read_text())
    m = re.search(signature, code)
    assert m, f"{path.name}: no function matching {signature!r} (the parsing code moved: update the test)"
    a, b = _block(code, m.end())
    return code[a:b]


CMP = re.compile(r'((?:[A-Za-z_]\w*)(?:\s*(?:\.|->)\s*\w+|\s*\[[^\]]*\])*)\s*(?:==|!=)\s*"((?:[^"\\]|\\.)*)"')
STRCMP = re.compile(r'\bstrn?cmp\(\s*([^,()]+?)\s*,\s*"((?:[^"\\]|\\.)*)"')


def comparisons(body: str) -> list[tuple[int, str, str]]:
    """(position, left expression without spaces, literal) of every comparison with a string literal."""
    found = [(m.start(), re.sub(r"\s+", "", m.group(1)), m.group(2)) for m in CMP.finditer(body)]
    found += [(m.start(), re.sub(r"\s+", "", m.group(1)), m.group(2)) for m in STRCMP.finditer(body)]
    return sorted(found)


@dataclass
class CodeKeywords:
    keywords: set[str]
    values: dict[str, set[str]]


def classify(body: str, key: frozenset[str], val: frozenset[str], ignore: frozenset[str], where: str) -> CodeKeywords:
    """Keywords are the literals compared with a key expression; a value literal belongs to the
    keyword compared last before it."""
    kws: set[str] = set()
    vals: dict[str, set[str]] = {}
    current = None
    for _, expr, lit in comparisons(body):
        if expr in key:
            kws.add(lit)
            current = lit
        elif expr in val:
            assert current is not None, f"{where}: value literal {lit!r} before any keyword"
            vals.setdefault(current, set()).add(lit)
        elif expr not in ignore:
            raise AssertionError(
                f'{where}: unclassified comparison {expr} == "{lit}"; '
                "classify the expression in tests/styles/test_docs_keywords.py"
            )
    return CodeKeywords(kws, vals)


@dataclass(frozen=True)
class Spec:
    """One marked keyword table and the parsing code it documents."""

    table: str
    page: str
    src: str = ""
    signature: str = ""
    key: frozenset[str] = frozenset()
    val: frozenset[str] = frozenset()
    ignore: frozenset[str] = frozenset()
    command: str | None = None  # regex of the example lines of this style
    generated: str | None = None  # template of a command that tries a candidate keyword
    reject: bool = True


SPECS = [
    Spec(
        "pair_style pfsph",
        "pair_pfsph.md",
        "pair_pfsph.cpp",
        r"\bPairPfsph::settings\s*\(",
        key=frozenset({"key"}),
        val=frozenset({"val"}),
        ignore=frozenset({"units"}),
        command=r"^pair_style\s+pfsph\b",
    ),
    Spec("pair_coeff pfsph", "pair_pfsph.md", command=r"^pair_coeff\b"),
    Spec("materials pfsph", "pair_pfsph.md", command=r"^pair_coeff\b", reject=False),
    Spec("material file", "pair_pfsph.md", reject=False),
    Spec(
        "fix pfsph/integrate",
        "fix_pfsph_integrate.md",
        "fix_pfsph_integrate.cpp",
        r"\bFixPfsphIntegrate::FixPfsphIntegrate\s*\(",
        key=frozenset({"key"}),
        val=frozenset({"val"}),
        command=r"^fix\s+\S+\s+\S+\s+pfsph/integrate\b",
    ),
    Spec(
        "fix pfsph/velocity",
        "fix_pfsph_velocity.md",
        "fix_pfsph_velocity.cpp",
        r"\bFixPfsphVelocity::FixPfsphVelocity\s*\(",
        ignore=frozenset({"s"}),
        command=r"^fix\s+\S+\s+\S+\s+pfsph/velocity\b",
    ),
    Spec(
        "fix pfsph/symmetry",
        "fix_pfsph_symmetry.md",
        "fix_pfsph_symmetry.cpp",
        r"\bFixPfsphSymmetry::FixPfsphSymmetry\s*\(",
        key=frozenset({"arg[iarg]"}),
        val=frozenset({"t"}),
        ignore=frozenset({"ax"}),
        command=r"^fix\s+\S+\s+\S+\s+pfsph/symmetry\b",
    ),
    Spec(
        "fix pfsph/contact",
        "fix_pfsph_contact.md",
        "fix_pfsph_contact.cpp",
        r"\bFixPfsphContact::FixPfsphContact\s*\(",
        key=frozenset({"key"}),
        val=frozenset({"val"}),
        command=r"^fix\s+\S+\s+\S+\s+pfsph/contact\b",
    ),
    Spec(
        "compute pfsph/global",
        "compute_pfsph_global.md",
        "compute_pfsph_global.cpp",
        r"\bComputePfsphGlobal::ComputePfsphGlobal\s*\(",
        key=frozenset({"key"}),
        val=frozenset({"val"}),
        command=r"^compute\s+\S+\s+\S+\s+pfsph/global\b",
    ),
    Spec(
        "compute pfsph/atom",
        "compute_pfsph_atom.md",
        "compute_pfsph_atom.cpp",
        r"\bComputePfsphAtom::ComputePfsphAtom\s*\(",
        key=frozenset({"k"}),
        command=r"^compute\s+\S+\s+\S+\s+pfsph/atom\b",
        generated="compute pfsph_doc_probe all pfsph/atom {kw}",
    ),
    Spec(
        "pfsph/set",
        "pfsph_set.md",
        "command_pfsph_set.cpp",
        r"\bPfsphSet::command\s*\(",
        key=frozenset({"key"}),
        val=frozenset({"val"}),
        command=r"^pfsph/set\b",
        generated="pfsph/set all {kw} 1.0",
    ),
    Spec(
        "fix PFSPH_STATE",
        "fix_pfsph_state.md",
        "fix_pfsph_state.cpp",
        r"\bFixPfsphState::FixPfsphState\s*\(",
        reject=False,
    ),
]
SPEC_IDS = [s.table for s in SPECS]

# context of each page's Examples block, and what a single substituted example line needs first
PAGE_BASE = {
    "pair_pfsph.md": BASE3D,
    "fix_pfsph_integrate.md": BASE3D + PAIR,
    "fix_pfsph_velocity.md": BASE3D + PAIR,
    "fix_pfsph_symmetry.md": BASE3D + PAIR,
    "fix_pfsph_contact.md": BASE3D + PAIR,
    "compute_pfsph_global.md": BASE3D + PAIR,
    "compute_pfsph_atom.md": BASE3D + PAIR,
    "pfsph_set.md": BASE3D + PAIR,
    "fix_pfsph_state.md": BASE3D + PAIR,
}
SINGLE_LINE_PRELUDE = {"pfsph_set.md": "run 0 post no\n"}
# pages whose examples are also run for 0 steps (the pair page switches to 'dim 1' on purpose)
RUN_AFTER_EXAMPLES = {p for p in PAGE_BASE if p != "pair_pfsph.md"}


def pair_coeff_code() -> tuple[CodeKeywords, set[str]]:
    """(keywords of the pair_coeff line, keys of a material file): PairPfsph::coeff reads the
    line, pfsph::parse_material_file the file, and both take the parameters Material::is_parameter
    accepts."""

    def literals(path: Path, signature: str, where: str, allowed: set[str]) -> set[str]:
        body = function_body(path, signature)
        found = set()
        for _, expr, lit in comparisons(body):
            if expr not in allowed:
                raise AssertionError(f'{where}: unclassified comparison {expr} == "{lit}"')
            found.add(lit)
        return found

    params = literals(src_file("material.h"), r"\bbool\s+is_parameter\s*\(", "Material::is_parameter", {"key"})
    inline = literals(src_file("pair_pfsph.cpp"), r"\bPairPfsph::coeff\s*\(", "PairPfsph::coeff", {"key", "arg[2]"})
    filekeys = literals(
        src_file("material_file.h"), r"\bMaterialSpec\s+parse_material_file\s*\(", "pfsph::parse_material_file", {"key"}
    )
    assert params and "file" in inline and "units" in filekeys, "the material parsing moved: update the test"
    return CodeKeywords(inline | params, {}), filekeys | params


def material_models() -> set[str]:
    body = function_body(src_file("material.h"), r"\bMaterial\s*\(\s*const\s+std::string\s*&\s*model\b")
    return {lit for _, expr, lit in comparisons(body) if expr == "model"}


def code_keywords(spec: Spec) -> CodeKeywords:
    if spec.table == "pair_coeff pfsph":
        return pair_coeff_code()[0]
    if spec.table == "material file":
        return CodeKeywords(pair_coeff_code()[1], {})
    if spec.table == "materials pfsph":
        return CodeKeywords(material_models(), {})
    body = function_body(src_file(spec.src), spec.signature)
    return classify(body, spec.key, spec.val, spec.ignore, f"{spec.src} {spec.signature}")


def generator_alphabet(spec: Spec) -> str:
    """Characters the parser builds keywords from: its char literals and its character-set strings."""
    body = function_body(src_file(spec.src), spec.signature)
    chars = set(re.findall(r"'([^'\\])'", body))
    for s in re.findall(r'const\s+char\s*\*\s*\w+\s*=\s*"([^"]*)"', body):
        chars |= set(s)
    return "".join(sorted(chars))


# --------------------------------------------------------------------------- running LAMMPS


class Lmp:
    """An in-process LAMMPS instance whose errors come back as strings."""

    def __init__(self, cwd: Path, log: Path | None = None):
        self.cwd = cwd
        self.lmp = lammps(cmdargs=["-log", str(log) if log else "none", "-screen", "none", "-nocite"])

    def run(self, text: str) -> str | None:
        try:
            self.lmp.commands_string(text)
        except Exception as e:  # LAMMPS errors: "ERROR: ..."
            return str(e)
        return None

    def close(self):
        self.lmp.close()


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # dumps and logs of the examples land here
    return tmp_path


def run_deck(cwd: Path, text: str, log: Path | None = None) -> str | None:
    inst = Lmp(cwd, log)
    try:
        return inst.run(text)
    finally:
        inst.close()


# --------------------------------------------------------------------------- 1. static checks


def test_every_page_has_its_tables():
    for page in sorted(PAGE_BASE):
        assert (DOCS / page).is_file(), f"docs/{page} is missing"
    for spec in SPECS:
        assert spec.table in parse_tables(spec.page), f"docs/{spec.page}: no '<!-- keywords: {spec.table} -->'"
    index = (DOCS / "README.md").read_text()
    for page in sorted(PAGE_BASE) + ["method.md", "install.md"]:
        assert f"({page})" in index, f"docs/README.md does not link {page}"


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_documented_literal_keywords_equal_the_code(spec):
    doc = parse_tables(spec.page)[spec.table]
    code = code_keywords(spec)
    documented = doc.keywords
    if spec.generated:
        # keywords built from characters are checked by test_generated_keywords_are_documented
        alphabet = generator_alphabet(spec)
        documented = {k for k in documented if k in code.keywords or not set(k) <= set(alphabet) or len(k) > 3}
    missing = code.keywords - documented
    extra = documented - code.keywords
    assert not missing, (
        f"docs/{spec.page} ({spec.table}) does not document keywords the code accepts: {sorted(missing)}"
    )
    assert not extra, f"docs/{spec.page} ({spec.table}) documents keywords the code does not accept: {sorted(extra)}"


@pytest.mark.parametrize("spec", SPECS, ids=SPEC_IDS)
def test_documented_values_equal_the_code(spec):
    doc = parse_tables(spec.page)[spec.table]
    code = code_keywords(spec)
    for kw in sorted(doc.keywords | set(code.values)):
        assert doc.values(kw) == code.values.get(kw, set()), (
            f"docs/{spec.page} ({spec.table}): keyword {kw} takes the literal values "
            f"{sorted(code.values.get(kw, set()))} in the code, the manual lists {sorted(doc.values(kw))}"
        )


def test_shipped_material_files_use_documented_keys():
    keys = parse_tables("pair_pfsph.md")["material file"].keywords
    files = sorted(POTENTIALS.glob("*.pfsph"))
    assert files, "no material files in potentials/"
    page = (DOCS / "pair_pfsph.md").read_text()
    for f in files:
        lines = [ln.split("#", 1)[0].split() for ln in f.read_text().splitlines()]
        lines = [ln for ln in lines if ln]
        assert lines[0][0] == "units", f"{f.name}: the first keyword must be units"
        used = {ln[0] for ln in lines}
        assert used <= keys, f"{f.name} uses undocumented keys {sorted(used - keys)}"
        assert f"`{f.name}`" in page, f"docs/pair_pfsph.md does not list the shipped file {f.name}"


# --------------------------------------------------------------------------- 2. generated keywords


@pytest.mark.parametrize("spec", [s for s in SPECS if s.generated], ids=[s.table for s in SPECS if s.generated])
def test_generated_keywords_are_documented(spec, in_tmp):
    alphabet = generator_alphabet(spec)
    assert alphabet, f"{spec.src}: no characters to build keywords from"
    literal = code_keywords(spec).keywords
    candidates = ["".join(p) for n in (1, 2, 3) for p in itertools.product(alphabet, repeat=n)]
    candidates = [c for c in candidates if c not in literal]
    inst = Lmp(in_tmp)
    try:
        assert inst.run(PAGE_BASE[spec.page] + SINGLE_LINE_PRELUDE.get(spec.page, "")) is None
        accepted = set()
        for c in candidates:
            if inst.run(spec.generated.format(kw=c)) is None:
                accepted.add(c)
                if spec.generated.startswith("compute"):
                    inst.run("uncompute pfsph_doc_probe")
    finally:
        inst.close()
    assert accepted, f"{spec.table}: no generated keyword accepted; is the candidate template right?"
    doc = parse_tables(spec.page)[spec.table].keywords
    in_space = {k for k in doc if k not in literal and set(k) <= set(alphabet) and len(k) <= 3}
    assert accepted - doc == set(), f"docs/{spec.page}: undocumented keywords {sorted(accepted - doc)}"
    assert in_space - accepted == set(), (
        f"docs/{spec.page}: documented keywords rejected by the code {sorted(in_space - accepted)}"
    )
    outside = doc - literal - accepted
    assert not outside, f"docs/{spec.page}: documented keywords the code does not accept: {sorted(outside)}"


# --------------------------------------------------------------------------- 3. dynamic checks


@pytest.mark.parametrize("page", sorted(PAGE_BASE))
def test_examples_run(page, in_tmp):
    lines = examples(page)
    text = PAGE_BASE[page] + "\n".join(lines) + "\n"
    if page in RUN_AFTER_EXAMPLES:
        if not any(re.match(r"^fix\s+\S+\s+\S+\s+pfsph/integrate\b", ln) for ln in lines):
            text += "fix pfsph_doc_step all pfsph/integrate\n"
        text += "run 0 post no\n"
    err = run_deck(in_tmp, text)
    assert err is None, f"docs/{page}: the Examples do not run: {err}"


@pytest.mark.parametrize("spec", [s for s in SPECS if s.command], ids=[s.table for s in SPECS if s.command])
def test_every_keyword_appears_in_the_examples(spec):
    lines = [ln.split() for ln in examples(spec.page) if re.match(spec.command, ln)]
    assert lines, f"docs/{spec.page}: no example of {spec.table}"
    tokens = {t for ln in lines for t in ln}
    missing = parse_tables(spec.page)[spec.table].keywords - tokens
    assert not missing, f"docs/{spec.page}: keywords without an example: {sorted(missing)}"


def _value_cases():
    for spec in SPECS:
        if not spec.command:
            continue
        table = parse_tables(spec.page)[spec.table]
        for kw in sorted(table.keywords):
            for value in sorted(table.values(kw)):
                yield pytest.param(spec, kw, value, id=f"{spec.table}:{kw}={value}")


@pytest.mark.parametrize("spec,kw,value", list(_value_cases()))
def test_documented_values_are_accepted(spec, kw, value, in_tmp):
    line = next((ln.split() for ln in examples(spec.page) if re.match(spec.command, ln) and kw in ln.split()), None)
    assert line, f"docs/{spec.page}: no example line with {kw}"
    k = line.index(kw)
    assert k + 1 < len(line), f"docs/{spec.page}: {kw} has no value in {' '.join(line)}"
    line[k + 1] = value
    text = PAGE_BASE[spec.page] + SINGLE_LINE_PRELUDE.get(spec.page, "") + " ".join(line) + "\n"
    err = run_deck(in_tmp, text)
    assert err is None, f"{' '.join(line)}: {err}"


@pytest.mark.parametrize(
    "spec", [s for s in SPECS if s.command and s.reject], ids=[s.table for s in SPECS if s.command and s.reject]
)
def test_undocumented_keyword_is_rejected(spec, in_tmp):
    line = next(ln for ln in examples(spec.page) if re.match(spec.command, ln))
    bogus = "no_such_keyword"
    assert bogus not in parse_tables(spec.page)[spec.table].keywords
    text = PAGE_BASE[spec.page] + SINGLE_LINE_PRELUDE.get(spec.page, "") + f"{line} {bogus} 1\n"
    err = run_deck(in_tmp, text)
    assert err is not None, f"{line} {bogus} 1 was accepted"
    assert err.startswith("ERROR") and bogus in err, f"the error does not name the keyword: {err}"


def test_internal_state_fix_takes_no_arguments(in_tmp):
    assert parse_tables("fix_pfsph_state.md")["fix PFSPH_STATE"].keywords == set()
    err = run_deck(in_tmp, BASE3D + PAIR + "fix PFSPH_STATE all PFSPH_STATE no_such_keyword\n")
    assert err is not None and "takes no arguments" in err, err


# --------------------------------------------------------------------------- 4. defaults

# (table, keyword) -> how to read the value in use from the log of a default run
DEFAULT_CHECKS = {
    ("fix pfsph/integrate", "scheme"): ("integrate", "scheme", str),
    ("fix pfsph/integrate", "cfl"): ("integrate", "cfl", float),
    ("fix pfsph/integrate", "kappa4"): ("integrate", "kappa4", float),
    ("fix pfsph/integrate", "kappa2"): ("integrate", "kappa2", float),
    ("fix pfsph/integrate", "sensor"): ("integrate", "sensor", float),
    ("fix pfsph/integrate", "sensor_form"): ("integrate", "sensor_form", str),
    ("fix pfsph/integrate", "angmom"): ("integrate", "angmom", str),
    ("pair_style pfsph", "hratio"): ("bonds", "hratio", float),
    ("pair_style pfsph", "correction"): ("bonds", "correction", str),
}
INTEGRATE_LOG = re.compile(
    r"pfsph/integrate: scheme (?P<scheme>\w+), dt = \S+ \(dt c_p/h = (?P<cfl>[^,]+), .*?"
    r"kappa4 = (?P<kappa4>\S+), kappa2 = (?P<kappa2>\S+) \(sensor (?P<sensor_form>\w+) (?P<sensor>[^)]+)\), "
    r"angmom (?P<angmom>\w+)"
)
BONDS_LOG = re.compile(r"reference bonds built: dim \d, h = (?P<h>\S+) .* (?P<correction>\w+) correction")


def test_documented_defaults_are_the_code_defaults(in_tmp):
    log = in_tmp / "defaults.log"
    err = run_deck(in_tmp, BASE3D + PAIR + "fix step all pfsph/integrate\nrun 0 post no\n", log=log)
    assert err is None, err
    text = log.read_text()
    mi, mb = INTEGRATE_LOG.search(text), BONDS_LOG.search(text)
    assert mi and mb, f"the log lines of fix pfsph/integrate / the bond build changed:\n{text[-3000:]}"
    found = dict(mi.groupdict())
    found["hratio"] = str(float(mb.group("h")) / DX)
    found["correction"] = mb.group("correction")
    tables = {s.table: parse_tables(s.page)[s.table] for s in SPECS}
    for (table, kw), (_, key, kind) in DEFAULT_CHECKS.items():
        doc = tables[table].default(kw)
        assert doc is not None, f"{table}: the Default cell of {kw} has no `value`"
        if kind is float:
            assert float(found[key]) == pytest.approx(float(doc), rel=2e-3), (
                f"{table} {kw}: the manual says {doc}, the code uses {found[key]}"
            )
        else:
            assert found[key] == doc, f"{table} {kw}: the manual says {doc}, the code uses {found[key]}"
