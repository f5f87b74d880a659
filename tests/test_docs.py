"""Every fenced code block of README.md and docs/*.md runs, and shown output matches.

The rules (languages, output comparison, ``<!-- docs-test: ... -->`` directives) are in
docs/CONVENTIONS.md, section "Documentation code blocks". Blocks of one page share one
temporary directory and run in document order.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINKED = ("robolearn", "models", "experiments", "notebooks", "tools")
#: Where a documented command may write (git-ignored output folders): run from a clone, it
#: leaves nothing else behind.
OUTPUT_DIRS = ("out", "runs", "reproduce", "reproduce-quick", "notebook_output")
LANGUAGES = {"bash", "console", "python", "text"}
TIMEOUT = 600
# Words that belong to the project's bookkeeping, not to a reader.
INTERNAL = re.compile(r"\bissue \d+\b|shared 2-core|\.\./shared|the shared machine", re.IGNORECASE)


# ---------------------------------------------------------------------------- parsing


@dataclass
class Block:
    page: Path
    line: int  # 1-based line of the opening fence
    lang: str
    text: str
    directives: list[tuple[str, str]] = field(default_factory=list)
    output: str | None = None  # expected stdout of a bash/python block (a following text block)

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


_FENCE = re.compile(r"^(\s*)(`{3,}|~{3,})\s*([\w+-]*)")
_DIRECTIVE = re.compile(r"^\s*<!--\s*docs-test:\s*(.*?)\s*-->\s*$")


def parse_page(path: Path) -> list[Block]:
    """The fenced blocks of one markdown page, with their directives."""
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks: list[Block] = []
    pending: list[tuple[str, str]] = []
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        d = _DIRECTIVE.match(lines[i])
        if d:
            word, _, rest = d.group(1).partition(" ")
            pending.append((word.rstrip(":"), rest.strip()))
            i += 1
            continue
        if not m:
            if lines[i].strip():
                pending = []
            i += 1
            continue
        indent, fence, lang = m.groups()
        start = i
        body = []
        i += 1
        while i < len(lines) and not lines[i].strip().startswith(fence):
            body.append(lines[i][len(indent):] if lines[i].startswith(indent) else lines[i])
            i += 1
        i += 1
        text = "\n".join(body) + "\n"
        if lang == "text" and blocks and blocks[-1].lang in ("bash", "python") \
                and blocks[-1].output is None and _adjacent(lines, blocks[-1], start):
            blocks[-1].output = text
        else:
            blocks.append(Block(path, start + 1, lang, text, pending))
        pending = []
    return blocks


def _adjacent(lines: list[str], previous: Block, start: int) -> bool:
    """Whether only blank lines separate the fence at ``start`` from the block before it."""
    j = start - 1
    while j >= 0 and not lines[j].strip():
        j -= 1
    return j >= 0 and lines[j].strip().startswith(("```", "~~~")) and j > previous.line - 1


def indented_commands(path: Path) -> list[int]:
    """Lines of indented (non-fenced) code blocks that look like commands."""
    bad, in_fence = [], False
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if _FENCE.match(line):
            in_fence = not in_fence
        elif not in_fence and re.match(r"\s{4,}(\$ |robolearn |python |make )", line):
            bad.append(n)
    return bad


ALL_BLOCKS = [b for page in PAGES for b in parse_page(page)]


# --------------------------------------------------------------------- output matching

_NUM = re.compile(r"(?<![\w.])[-+]?(?:\d+\.\d+|\d+)(?:[eE][-+]?\d+)?(?![\w.])")
_ANY_NUM = r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?nan|[-+]?inf)"


def _strip_comments(expected: str) -> str:
    return "\n".join(re.sub(r"\s{2,}#\s.*$", "", line) for line in expected.splitlines())


def output_mismatch(expected: str, actual: str) -> str | None:
    """``None`` when ``actual`` matches ``expected`` under the documented rules, else why not."""
    expected = _strip_comments(expected).strip()
    if not expected:
        return None
    pattern, numbers = [], []
    pieces = re.split(r"(\.\.\.)", expected)
    for k, piece in enumerate(pieces):
        if piece == "...":
            pattern.append(r"[\s\S]*?")
            continue
        # Whitespace next to an ellipsis may be swallowed by it.
        lead = r"\s*" if k > 0 and piece[:1].isspace() else ""
        trail = r"\s*" if k + 1 < len(pieces) and piece[-1:].isspace() else ""
        pattern.append(lead)
        if lead:
            piece = piece.lstrip()
        if trail:
            piece = piece.rstrip()
        pos = 0
        for m in _NUM.finditer(piece):
            pattern.append(_literal(piece[pos:m.start()]))
            pattern.append(_ANY_NUM)
            numbers.append(m.group())
            pos = m.end()
        pattern.append(_literal(piece[pos:]))
        pattern.append(trail)
    regex = re.compile(r"\s*" + "".join(pattern) + r"\s*", re.DOTALL)
    # Try every way the ellipses can split the output: the first match whose numbers agree wins.
    return _match_numbers(regex, actual.strip(), numbers)


def _literal(text: str) -> str:
    parts = re.split(r"(\s+)", text)
    return "".join(r"\s+" if p and p.isspace() else re.escape(p) for p in parts)


def _match_numbers(regex: re.Pattern, actual: str, numbers: list[str]) -> str | None:
    m = regex.fullmatch(actual)
    if m is None:
        return "the output does not have the shown form"
    for shown, got in zip(numbers, m.groups(), strict=True):
        try:
            value = float(got)
        except ValueError:
            return f"{got!r} is not a number (shown: {shown})"
        # The page shows what the command prints: the same number (1.50 is 1.5), not a
        # rounding of it; a command whose output reads better rounded rounds it itself.
        if value != float(shown):
            return f"the command prints {got}, the page shows {shown}"
    return None


# -------------------------------------------------------------------------- execution

_DIRS: dict[Path, Path] = {}


def page_dir(page: Path, factory) -> Path:
    """The temporary working directory shared by the blocks of one page."""
    if page not in _DIRS:
        d = factory.mktemp(page.stem)
        for name in LINKED:
            (d / name).symlink_to(ROOT / name, target_is_directory=True)
        _DIRS[page] = d
    return _DIRS[page]


def environment(tmp: Path, extra: dict[str, str]) -> dict[str, str]:
    bindir = tmp / ".bin"
    if not bindir.exists():
        bindir.mkdir()
        for name, line in (("python", f'exec {shlex.quote(sys.executable)} "$@"'),
                           ("robolearn", f'exec {shlex.quote(sys.executable)} -m robolearn "$@"')):
            script = bindir / name
            script.write_text(f"#!/bin/sh\n{line}\n")
            script.chmod(0o755)
    env = dict(os.environ)
    env.pop("ROBOLEARN_QUICK", None)
    env.update({
        "PATH": f"{bindir}{os.pathsep}{env.get('PATH', '')}",
        "PYTHONPATH": os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p),
        "MPLBACKEND": "Agg",
        "COLUMNS": "100",
    })
    env.update(extra)
    return env


def apply_directives(block: Block) -> tuple[str, dict[str, str]]:
    text, env = block.text, {}
    for word, arg in block.directives:
        if word == "replace":
            old, new = json.loads("[" + re.sub(r'"\s+"', '", "', arg, count=1) + "]")
            assert old in text, f"{block.id}: replace {old!r} matches nothing"
            text = text.replace(old, new)
        elif word == "env":
            name, _, value = arg.partition("=")
            env[name] = value
        elif word not in ("slow", "skip", "requires"):
            raise AssertionError(f"{block.id}: unknown docs-test directive {word!r}")
    return text, env


def run(args: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=TIMEOUT)


def check(block: Block, proc: subprocess.CompletedProcess, what: str, expected: str | None) -> None:
    assert proc.returncode == 0, (
        f"{block.id}: {what} exited {proc.returncode}\n--- stdout\n{proc.stdout[-3000:]}"
        f"\n--- stderr\n{proc.stderr[-3000:]}")
    assert "Traceback (most recent call last)" not in proc.stderr, f"{block.id}: {what}\n{proc.stderr}"
    def words(text: str) -> str:  # every number (and a placeholder N, M) reads N: counts vary
        return " ".join(re.sub(r"[-+]?\d[\d.e+-]*|\b[NM]\b", "N", text).split())

    page = words(block.page.read_text(encoding="utf-8"))
    for line in proc.stderr.splitlines():  # issue 30: the docs show every warning a command prints
        start = words(" ".join(line.split()[:5]))  # the warning's first words (paths vary)
        if start.lower().startswith(("warning:", "warn:")):
            assert start in page, (f"{block.id}: {what} warns {line.strip()!r} on stderr, which "
                                        f"{block.page.name} does not show")
    if expected is not None:
        why = output_mismatch(expected, proc.stdout)
        assert why is None, (f"{block.id}: {what}: {why}\n--- shown\n{expected}\n--- actual stdout\n"
                             f"{proc.stdout[-4000:]}")


def console_commands(text: str) -> list[tuple[str, str]]:
    """``(command, expected output)`` pairs of a console block."""
    pairs: list[list[str]] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("$ "):
            cmd = line[2:]
            while cmd.endswith("\\") and i + 1 < len(lines):
                i += 1
                cmd = cmd[:-1] + " " + lines[i].strip()
            pairs.append([cmd, ""])
        elif pairs:
            pairs[-1][1] += line + "\n"
        elif line.strip():
            raise AssertionError(f"console block line {line!r} comes before any '$ ' command")
        i += 1
    return [(c, o) for c, o in pairs]


def _marks(block: Block):
    words = {w for w, _ in block.directives}
    marks = []
    if "slow" in words:
        marks.append(pytest.mark.slow)
    if "skip" in words:
        reason = dict(block.directives)["skip"]
        marks.append(pytest.mark.skip(reason=f"docs-test skip: {reason}"))
    for dist in (arg for w, arg in block.directives if w == "requires"):
        try:
            importlib.metadata.distribution(dist)
        except importlib.metadata.PackageNotFoundError:
            marks.append(pytest.mark.skip(reason=f"docs-test requires the optional package {dist}"))
    return marks


RUNNABLE = [b for b in ALL_BLOCKS if b.lang in ("bash", "console", "python")]


@pytest.mark.parametrize("block", [pytest.param(b, id=b.id, marks=_marks(b)) for b in RUNNABLE])
def test_block_runs(block: Block, tmp_path_factory):
    cwd = page_dir(block.page, tmp_path_factory)
    text, extra = apply_directives(block)
    env = environment(cwd, extra)
    if block.lang == "python":
        script = cwd / f".block_{block.line}.py"
        script.write_text(text, encoding="utf-8")
        check(block, run([sys.executable, script.name], cwd, env), "python block", block.output)
    elif block.lang == "bash":
        check(block, run(["bash", "-euo", "pipefail", "-c", text], cwd, env), "bash block", block.output)
    else:
        commands = console_commands(text)
        assert commands, f"{block.id}: console block without a '$ ' command"
        for cmd, expected in commands:
            check(block, run(["bash", "-euo", "pipefail", "-c", cmd], cwd, env), f"$ {cmd}", expected)
    stray = sorted(p.name for p in cwd.iterdir() if p.name not in (*LINKED, *OUTPUT_DIRS, ".bin")
                   and not p.name.startswith(".block_") and p.name != "MUJOCO_LOG.TXT")
    assert not stray, (f"{block.id}: the page's commands wrote {stray} into the working directory; "
                       f"write under one of {OUTPUT_DIRS} (git-ignored) instead")


# ---------------------------------------------------------------------- page structure


def test_every_block_has_a_known_language():
    bad = [f"{b.id} ({b.lang or 'no language'})" for b in ALL_BLOCKS if b.lang not in LANGUAGES]
    stray = [b.id for b in ALL_BLOCKS if b.lang == "text"]
    assert not bad, f"fenced blocks need one of {sorted(LANGUAGES)}: {bad}"
    assert not stray, f"text blocks must directly follow a bash or python block: {stray}"
    assert len(RUNNABLE) >= 20


def test_skips_are_rare_and_give_a_reason():
    skipped = [b for b in ALL_BLOCKS if any(w == "skip" for w, _ in b.directives)]
    assert all(len(dict(b.directives)["skip"]) > 20 for b in skipped)
    assert len(skipped) <= 2, [b.id for b in skipped]


def test_no_commands_in_indented_blocks():
    bad = {str(p.relative_to(ROOT)): indented_commands(p) for p in PAGES}
    assert not any(bad.values()), f"commands belong in fenced blocks (they get run): {bad}"


def test_no_internal_words():
    files = PAGES + sorted((ROOT / "notebooks").glob("*.py"))
    hits = [f"{p.relative_to(ROOT)}:{n}: {line.strip()}" for p in files
            for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) if INTERNAL.search(line)]
    assert not hits, "\n".join(hits)


def test_readme_is_short():
    assert len((ROOT / "README.md").read_bytes()) <= 12 * 1024


def test_relative_links_resolve():
    broken = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for target in re.findall(r"\]\(([^)\s]+)\)|src=\"([^\"]+)\"", text):
            link = next(t for t in target if t)
            if re.match(r"[a-z]+://|mailto:", link):
                continue
            path, _, anchor = link.partition("#")
            file = (page.parent / path).resolve() if path else page
            if not file.exists():
                broken.append(f"{page.relative_to(ROOT)}: {link}")
            elif anchor and file.suffix == ".md" and anchor not in _anchors(file):
                broken.append(f"{page.relative_to(ROOT)}: {link} (no such heading)")
    assert not broken, broken


def _anchors(page: Path) -> set[str]:
    out = set()
    for line in page.read_text(encoding="utf-8").splitlines():
        if m := re.match(r"#+\s+(.*)", line):
            slug = re.sub(r"[^\w\- ]", "", m.group(1).strip().lower())
            out.add(slug.replace(" ", "-"))
    return out


def test_generated_pages_are_current():
    from tools import gendocs

    stale = [str(p.relative_to(ROOT)) for p, text in gendocs.pages().items()
             if not p.exists() or p.read_text(encoding="utf-8") != text]
    assert not stale, f"{stale} differ from the generators' output: run `make docs`"


# ------------------------------------------------------------- the matcher itself


@pytest.mark.parametrize(("shown", "actual"), [
    ("reward -210403.84", "reward -210403.840000"),
    ("m1 = -0.0730 kg", "m1 =    -0.0730 kg"),
    ("a\n...\nz 2.6e-03", "a\nb\nc\nz 2.60e-03"),
    ('{"x": [8, 3], ... "y": 11, ...}', '{"x": [8, 3], "q": 1, "y": 11, "w": 2}'),
    ("throw.png   # the filmstrip", "throw.png"),
    ("", "anything"),
])
def test_matcher_accepts(shown, actual):
    assert output_mismatch(shown, actual) is None


@pytest.mark.parametrize(("shown", "actual"), [
    ("reward -210403.84", "reward -210403.85"),
    ("reward -210403.84", "reward -210403.83999999953"),  # a rounding is not what it prints
    ("z 2.6e-03", "z 2.648e-03"),
    ("m1 = -0.0730 kg", "m1 = -0.0731 kg"),
    ("count 11", "count 12"),
    ("g = 9.57", "g = 9.57\nextra line"),
    ("IMPLAUSIBLE estimate", "plausible estimate"),
    ("value 1.5", "value nan"),
])
def test_matcher_rejects(shown, actual):
    assert output_mismatch(shown, actual) is not None


def test_parser_reads_directives_and_outputs(tmp_path):
    page = tmp_path / "p.md"
    page.write_text('Intro.\n\n<!-- docs-test: replace "a" "b" -->\n<!-- docs-test: slow -->\n'
                    "```bash\necho a\n```\n```text\nb\n```\n\nProse.\n\n```python\nprint(1)\n```\n")
    blocks = parse_page(page)
    assert [(b.lang, b.output) for b in blocks] == [("bash", "b\n"), ("python", None)]
    assert blocks[0].directives == [("replace", '"a" "b"'), ("slow", "")]
    assert apply_directives(blocks[0])[0] == "echo b\n"


# ------------------------------------------------------------- numbers from their sources


def _sources():
    return {"bench": {"rows": [{"benchmark": "b", "case": "c, --json", "ratio": 2.069},
                               {"benchmark": "b", "case": "c, --json", "baseline": "other", "ratio": 0.5}]},
            "reference": {"numbers": {"x": {"rates": [0.25, 0.5]}}},
            "timings": {"quick": {"wall_seconds": {"a": 10.2, "b": 20.4}}},
            "data": {"study": {"script": "tools/x.py", "error": [0.0069]}}}


def test_values_are_filled_from_their_sources():
    from tools import gendocs

    text = ('ratio <!-- value: bench b "c, --json" ratio .3g -->1.01<!-- /value -->x, '
            "rate <!-- value: reference numbers/x/rates/-1 .0% -->?<!-- /value -->, "
            "<!-- value: timing quick total .0f --><!-- /value --> s")
    assert gendocs.fill_values(text, _sources()) == (
        'ratio <!-- value: bench b "c, --json" ratio .3g -->2.07<!-- /value -->x, '
        "rate <!-- value: reference numbers/x/rates/-1 .0% -->50%<!-- /value -->, "
        "<!-- value: timing quick total .0f -->31<!-- /value --> s")


def test_a_baseline_or_a_data_file_picks_the_value():
    from tools import gendocs

    text = ('<!-- value: bench b "c, --json" oth ratio .2f -->?<!-- /value --> '
            "<!-- value: data study error/0 .2% -->?<!-- /value -->")
    assert gendocs.fill_values(text, _sources()) == (
        '<!-- value: bench b "c, --json" oth ratio .2f -->0.50<!-- /value --> '
        "<!-- value: data study error/0 .2% -->0.69%<!-- /value -->")


def test_data_files_name_their_script():
    """Each docs/data file besides the reference run's says which script writes it."""
    from tools import gendocs

    for name, data in gendocs.sources()["data"].items():
        assert (ROOT / data["script"]).is_file(), f"docs/data/{name}.json: no script {data.get('script')}"


def _leaves(data, path=""):
    if isinstance(data, dict):
        return {k: v for key, sub in data.items() for k, v in _leaves(sub, f"{path}/{key}").items()}
    if isinstance(data, list):
        return {k: v for i, sub in enumerate(data) for k, v in _leaves(sub, f"{path}/{i}").items()}
    return {path: data}


def test_identification_studies_data_is_what_its_script_measures():
    """docs/data/identification_studies.json holds what `python -m tools.doc_studies` measures
    now (to 1e-3: the pages state two digits), so a change of the code shows up here."""
    from tools import doc_studies

    stored = _leaves(json.loads(doc_studies.OUT.read_text(encoding="utf-8")))
    measured = _leaves(doc_studies.measure())
    assert stored.keys() == measured.keys()
    for key, value in measured.items():
        assert stored[key] == (pytest.approx(value, rel=1e-3) if isinstance(value, float) else value), key


@pytest.mark.parametrize("spec", ['bench b "no such case" ratio .3g', "reference numbers/y .3g",
                                  "timing full a .0f", "guess x .3g", "reference numbers/x d",
                                  'bench b "c, --json" nobody ratio .3g', "data nofile x .3g",
                                  "data study nokey .3g"])
def test_a_marker_without_a_source_is_an_error(spec):
    from tools import gendocs

    with pytest.raises(gendocs.SourceError):
        gendocs.fill_values(f"<!-- value: {spec} -->1<!-- /value -->", _sources())


def test_every_stated_measurement_has_a_marker():
    """A duration the prose states comes from a recorded run (a value marker) or is not
    stated; the grid-world CLI ratios come from benchmarks/results.json."""
    from tools import gendocs

    for page in (ROOT / "README.md", ROOT / "docs" / "reproduce.md", ROOT / "docs" / "exploration.md"):
        text = gendocs._VALUE.sub("", page.read_text(encoding="utf-8"))
        text = re.sub(r"```.*?```", "", text, flags=re.DOTALL)
        durations = re.findall(r"\b\d+(?:\.\d+)? ?(?:s|min|minutes)\b(?! of the)", text)
        assert not durations, f"{page.name}: {durations} stated without a source"
    gridworld = (ROOT / "docs" / "gridworld.md").read_text(encoding="utf-8")
    assert len(re.findall(r'<!-- value: bench "gridworld CLI"', gridworld)) == 4


#: Pages whose measured speed ratios all come from benchmarks/results.json.
RATIO_PAGES = ("throw.md", "gridworld.md", "policy_search.md", "identification.md")
_RATIO = re.compile(r"(?<![\w.<=])(?<![<=] )\d+(?:\.\d+)?(?:-\d+(?:\.\d+)?)?x\b")


@pytest.mark.parametrize("name", RATIO_PAGES)
def test_measured_ratios_have_a_marker(name):
    """A speed ratio (``0.94x``, ``1.3-1.6x``) in prose or a table comes from a value marker;
    targets (``<= 1x``, ``< 1.25x``) and code spans are not measurements."""
    from tools import gendocs

    text = gendocs._VALUE.sub("", (ROOT / "docs" / name).read_text(encoding="utf-8"))
    text = re.sub(r"`[^`\n]*`", "", re.sub(r"```.*?```", "", text, flags=re.DOTALL))
    bare = [m.group() for m in _RATIO.finditer(text)]
    assert not bare, f"{name}: ratios {bare} stated without a source"


def test_ratio_check_finds_bare_ratios():
    assert [m.group() for m in _RATIO.finditer("0.94x and 1.3-1.6x, target <= 1x, < 1.25x, 0.15x")] == \
        ["0.94x", "1.3-1.6x", "0.15x"]
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    assert not re.search(r"~\s*\d+\s*(s|min)\b", makefile), "durations belong in the recorded runs"
