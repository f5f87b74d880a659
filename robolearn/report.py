"""A small document model rendered to Markdown and to self-contained HTML.

A report is a list of blocks; each block is a dict with a ``kind``:

- ``{"kind": "heading", "text": str, "level": int}``
- ``{"kind": "paragraph", "text": str}`` (inline Markdown: ``**bold**``, ``_italic_`` or
  ``*italic*``, ```code```; the HTML renders them, and :func:`check_report` fails a report
  whose HTML still shows a marker)
- ``{"kind": "table", "header": [str, ...], "rows": [[cell, ...], ...]}``
- ``{"kind": "figure", "path": Path, "caption": str}`` (a PNG; the HTML embeds it)
- ``{"kind": "list", "items": [str, ...]}``

:func:`check_report` checks a written report folder (every link resolves, the HTML shows
no literal Markdown marker, no table cell is ``nan``, no sentence is repeated).

Markdown links figures by relative path; HTML inlines them as base64, so
``report.html`` can be mailed or opened anywhere.

The report contract of ``robolearn reproduce``: each strand has a
``robolearn/<strand>/report.py`` with ``part(out_dir, options) -> Part``. It writes
its figures under ``out_dir`` (absolute) and returns a :class:`Part`: a title,
report blocks and the numbers for ``results.json``. :class:`Options` carries the
run's settings (quick, seed, profiles, course data) to every part; each random
process of a part derives its seed from ``options.seed``.

The same module declares its parts: ``parts(options) -> list[PartSpec]`` gives each
part's name, its function, its place in the report, its README gallery figures and
the :class:`Comparison` blocks it sets up with another part. ``robolearn reproduce``
reads these declarations and names no strand itself.
"""

from __future__ import annotations

import base64
import html
import os
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.io import atomic_write_text

__all__ = [
    "Comparison", "Options", "Part", "PartSpec", "broken_links", "check_report", "figure",
    "figures", "fmt", "heading", "links", "paragraph", "table", "text_problems", "titled_table",
    "to_html", "to_markdown", "write_report",
]


@dataclass(frozen=True)
class Options:
    """What a reproduce run does; every part receives it (and it is part of the cache key).

    Attributes
    ----------
    quick : bool
        The reduced setting of every part (minutes instead of tens of minutes).
    seed : int
        Base seed (>= 0); every stochastic part derives its generators from it.
    profiles : tuple of str or None
        Throwing-task profiles for policy search, names of
        :data:`robolearn.throw.profiles.PROFILES`; None (the default) is every profile
        (``course`` and ``physical``), and the report then sets them side by side.
    course_data : str or None
        The course Spinbot recording; ``None`` skips the course-data rows.
    """

    quick: bool = False
    seed: int = 0
    profiles: tuple[str, ...] | None = None
    course_data: str | None = None

    def __post_init__(self) -> None:
        validate.seed("--seed", self.seed, strict=True)  # 1.0 is a typo here, not a seed
        from robolearn.throw.profiles import PROFILES  # the one list of profile names

        names = tuple(PROFILES)
        profiles = names if self.profiles is None else tuple(self.profiles)
        unknown = [p for p in profiles if p not in names]
        if unknown or not profiles:
            what = f"unknown profile {unknown[0]!r}" if unknown else "no profile"
            raise ParameterError("--profile", f"{what} (choose from {', '.join(names)})")
        object.__setattr__(self, "profiles", profiles)


@dataclass
class Part:
    """One part of the report: its title, report blocks and numbers (for ``results.json``)."""

    title: str
    blocks: list[dict] = field(default_factory=list)
    numbers: dict = field(default_factory=dict)

    @property
    def figures(self) -> list[Path]:
        """The figure files the blocks show."""
        return [Path(b["path"]) for b in self.blocks if b["kind"] == "figure"]


@dataclass(frozen=True)
class Comparison:
    """Blocks and numbers that set two parts side by side, drawn from their finished runs.

    Placed after the later of the two parts when both ran; its figures go to
    ``DIR/<name>/`` and its numbers to ``results.json`` under ``name``.

    Attributes
    ----------
    name : str
        Folder and ``results.json`` key.
    parts : (str, str)
        The names of the two parts compared, ``(first, second)``.
    blocks : callable
        ``blocks(numbers_first, numbers_second, folder, dir_first, dir_second) -> list
        of blocks``; ``folder`` is ``DIR/<name>`` (created), the dirs are the parts'.
    numbers : callable
        ``numbers(numbers_first, numbers_second) -> dict`` for ``results.json``.
    """

    name: str
    parts: tuple[str, str]
    blocks: Callable[[dict, dict, Path, Path, Path], list[dict]]
    numbers: Callable[[dict, dict], dict]


@dataclass(frozen=True)
class PartSpec:
    """What a strand's ``report.parts(options)`` declares for each of its parts.

    Attributes
    ----------
    name : str
        The part's folder under ``DIR``, its key in ``results.json`` and its name for
        ``--only``.
    run : callable
        ``run(out_dir, options) -> Part``.
    order : int
        Place in the report (smaller first; equal orders keep the declared order).
    gallery : tuple of (str, str)
        README gallery figures: ``(PNG path relative to the part's folder, caption)``.
    comparisons : tuple of Comparison
        Blocks that compare this part with another one.
    """

    name: str
    run: Callable[[Path, Options], Part]
    order: int
    gallery: tuple[tuple[str, str], ...] = ()
    comparisons: tuple[Comparison, ...] = ()


_CSS = """
body { font-family: -apple-system, 'Segoe UI', Helvetica, Arial, sans-serif; max-width: 60em;
       margin: 2em auto; padding: 0 1em; color: #222; line-height: 1.45; }
h1, h2, h3 { border-bottom: 1px solid #ddd; padding-bottom: .2em; }
table { border-collapse: collapse; margin: 1em 0; font-size: 90%; }
th, td { border: 1px solid #ccc; padding: .3em .6em; text-align: right; }
th { background: #f3f3f3; } td:first-child, th:first-child { text-align: left; }
figure { margin: 1.5em 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { color: #555; font-size: 90%; } code { background: #f4f4f4; padding: 0 .2em; }
"""


def heading(text: str, level: int = 2) -> dict:
    return {"kind": "heading", "text": text, "level": level}


def paragraph(text: str) -> dict:
    return {"kind": "paragraph", "text": text}


def table(header: list[str], rows: list[list]) -> dict:
    return {"kind": "table", "header": header, "rows": rows}


def figure(path: str | Path, caption: str) -> dict:
    return {"kind": "figure", "path": Path(path), "caption": caption}


def figures(items: list, *, base: Path | None = None) -> list[dict]:
    """Figure blocks for the PNGs among ``items`` (``(path, caption)`` pairs or
    ``{"path", "caption"}`` dicts); a relative path is taken relative to ``base``."""
    blocks = []
    for item in items:
        if isinstance(item, dict):
            path, caption = Path(item["path"]), item.get("caption", "")
        else:
            path, caption = Path(item[0]), item[1]
        if path.suffix.lower() == ".png":
            if not path.is_absolute() and base is not None:
                path = Path(base) / path
            blocks.append(figure(path, caption))
    return blocks


def titled_table(title: str, header: list[str], rows: list[list]) -> list[dict]:
    """A bold title line and its table."""
    return ([paragraph(f"**{title}**")] if title else []) + [table(header, rows)]


def fmt(value, digits: int = 4) -> str:
    """Compact number formatting for tables (``None``, a missing number, is ``n/a``)."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if value != value:  # NaN
            return "nan"
        if value == 0 or 1e-3 <= abs(value) < 1e5:
            return f"{value:.{digits}g}"
        return f"{value:.{max(digits - 1, 1)}e}"
    return str(value)


def to_markdown(blocks: list[dict], base: Path) -> str:
    out = []
    for b in blocks:
        kind = b["kind"]
        if kind == "heading":
            out.append("#" * b["level"] + " " + b["text"])
        elif kind == "paragraph":
            out.append(b["text"])
        elif kind == "list":
            out.append("\n".join(f"- {item}" for item in b["items"]))
        elif kind == "table":
            header = [_cell(h) for h in b["header"]]
            lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
            lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in b["rows"]]
            out.append("\n".join(lines))
        elif kind == "figure":
            rel = Path(os.path.relpath(b["path"], base)).as_posix()
            target = f"<{rel}>" if re.search(r"[\s()<>]", rel) else rel
            alt = re.sub(r"([\[\]])", r"\\\1", b["caption"])
            out.append(f"![{alt}]({target})\n\n*{b['caption']}*")
        else:
            raise ValueError(f"unknown block kind {kind!r}")
    return "\n\n".join(out) + "\n"


def _cell(value) -> str:
    """A table cell: a ``|`` inside it (``||grad R||``) would end the cell, so escape it."""
    return fmt(value).replace("|", "\\|")


#: A Markdown link or image target: ``](target)`` or ``](<target with spaces>)``.
_LINK = re.compile(r"\]\((?:<([^>]*)>|([^)\s]+))\)")


def links(markdown: str) -> list[str]:
    """The link and image targets of a Markdown text, in order."""
    return [a or b for a, b in _LINK.findall(markdown)]


def broken_links(md_path: str | os.PathLike) -> list[str]:
    """Targets in the Markdown file ``md_path`` that do not resolve to an existing file.

    Web links (``http(s)://``, ``mailto:``) and in-page anchors are not checked.
    """
    md_path = Path(md_path)
    base = md_path.parent
    broken = []
    for target in links(md_path.read_text(encoding="utf-8")):
        if re.match(r"^(https?:|mailto:|#)", target):
            continue
        if not (base / target.split("#", 1)[0]).is_file():
            broken.append(target)
    return broken


def check_report(out_dir: str | os.PathLike) -> list[str]:
    """Problems with a ``robolearn reproduce`` output folder (empty when it is complete).

    The folder must hold ``report.md``, ``report.html`` and ``results.json``, and
    every figure or file that ``report.md`` links must exist.
    """
    out_dir = Path(out_dir)
    problems = [f"{out_dir / name}: missing" for name in ("report.md", "report.html", "results.json")
                if not (out_dir / name).is_file()]
    if (out_dir / "report.md").is_file():
        md = out_dir / "report.md"
        if not links(md.read_text(encoding="utf-8")):
            problems.append(f"{md}: links no figure")
        problems += [f"{md}: link {t!r} does not resolve" for t in broken_links(md)]
    if (out_dir / "report.html").is_file():
        page = out_dir / "report.html"
        problems += [f"{page}: {why}" for why in text_problems(page.read_text(encoding="utf-8"))]
    return problems


#: Markdown markers that a rendered page must not show (the renderer turns them into tags).
_MARKERS = (re.compile(r"\*\*"), re.compile(r"(?<![\w\\])_(?=\S)[^<>]+?(?<=\S)_(?!\w)"),
            re.compile(r"(?<![\w*])\*(?=[^\s*])[^*<>]+?(?<=[^\s*])\*(?![\w*])"))


def _sentences(text: str) -> list[str]:
    """The sentences of a paragraph (split after a full stop followed by a capital)."""
    return [t.strip() for t in re.split(r"(?<=[.!?])\s+(?=[A-Z])", text) if len(t.strip()) > 30]


def text_problems(page: str) -> list[str]:
    """What a rendered ``report.html`` gets wrong as text.

    A literal Markdown marker (``**``, ``_x_``, ``*x*``) outside code, a table cell that
    is ``nan`` (a table gives the statistics of the finite trials and counts the others),
    a sentence that a paragraph or caption repeats, and a paragraph or caption that does
    not end with a full stop (a title, all bold or italic, is not a sentence).
    """
    body = re.sub(r"src='data:[^']*'", "", page)
    body = re.sub(r"<code>.*?</code>", "", body, flags=re.DOTALL)
    problems = []
    for kind, pattern in (("a Markdown marker", r"<(p|li|figcaption|h\d)>(.*?)</\1>"),):
        for _tag, inner in re.findall(pattern, body, flags=re.DOTALL):
            text = html.unescape(re.sub(r"<[^>]+>", "", inner))
            for marker in _MARKERS:
                if m := marker.search(text):
                    problems.append(f"shows {kind} {m.group()!r} in {text[:80]!r}")
                    break
            whole = re.fullmatch(r"\s*<(strong|em)>.*</\1>\s*", inner, flags=re.DOTALL)
            if _tag in ("p", "figcaption") and not whole and not re.search(r"[.!?:]\s*$", text):
                problems.append(f"has a sentence without a full stop: {text[-80:]!r}")
            seen = set()
            for sentence in _sentences(text):
                if sentence in seen:
                    problems.append(f"repeats the sentence {sentence[:80]!r}")
                seen.add(sentence)
    for cell in re.findall(r"<td>(.*?)</td>", body, flags=re.DOTALL):
        if re.search(r"(?<![\w.])[-+]?nan(?![\w])", cell, flags=re.IGNORECASE):
            problems.append(f"has a table cell {cell!r}")
    return problems


def _inline(text: str) -> str:
    """Inline Markdown to HTML: code spans first (their content stays literal), then
    ``**bold**``, then ``_italic_`` and ``*italic*`` where CommonMark would see emphasis
    (an underscore inside a word, ``mu_0``, or a star after one, ``V*``, stays text)."""
    parts = re.split(r"(`[^`]+`)", text)
    out = []
    for k, part in enumerate(parts):
        if k % 2:
            out.append(f"<code>{html.escape(part[1:-1])}</code>")
            continue
        part = html.escape(part)
        part = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", part)
        part = re.sub(r"(?<![\w\\])_(?=\S)(.+?)(?<=\S)_(?!\w)", r"<em>\1</em>", part)
        part = re.sub(r"(?<![\w*])\*(?=[^\s*])([^*]+?)(?<=[^\s*])\*(?![\w*])", r"<em>\1</em>", part)
        out.append(part)
    return "".join(out)


def to_html(blocks: list[dict], title: str) -> str:
    out = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
           f"</title><style>{_CSS}</style></head><body>"]
    for b in blocks:
        kind = b["kind"]
        if kind == "heading":
            out.append(f"<h{b['level']}>{_inline(b['text'])}</h{b['level']}>")
        elif kind == "paragraph":
            out.append(f"<p>{_inline(b['text'])}</p>")
        elif kind == "list":
            out.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b["items"]) + "</ul>")
        elif kind == "table":
            head = "".join(f"<th>{_inline(str(h))}</th>" for h in b["header"])
            rows = "".join("<tr>" + "".join(f"<td>{_inline(fmt(c))}</td>" for c in row) + "</tr>"
                           for row in b["rows"])
            out.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif kind == "figure":
            data = base64.b64encode(Path(b["path"]).read_bytes()).decode("ascii")
            out.append(f"<figure><img alt='{html.escape(b['caption'])}' "
                       f"src='data:image/png;base64,{data}'/>"
                       f"<figcaption>{_inline(b['caption'])}</figcaption></figure>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def write_report(blocks: list[dict], out_dir: Path, title: str) -> tuple[Path, Path]:
    """Write ``report.md`` and the self-contained ``report.html`` into ``out_dir``."""
    out_dir = Path(out_dir)
    md, page = out_dir / "report.md", out_dir / "report.html"
    atomic_write_text(md, to_markdown(blocks, out_dir))
    atomic_write_text(page, to_html(blocks, title))
    return md, page
