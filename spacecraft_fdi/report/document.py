# SPDX-License-Identifier: Apache-2.0
"""A small document model rendered to both Markdown and HTML (no third-party renderer).

The report is built as a list of blocks (headings, paragraphs, tables, figures, notes); the same
blocks are written as ``report.md`` (GitHub-flavoured Markdown) and ``report.html`` (one file,
figures referenced by relative path, so the output directory is self-contained and movable).

Inline markup in text: ``**bold**``, ```code``` and ``*italic*``; nothing else is interpreted.

Example:
    >>> doc = Document("Report")
    >>> doc.paragraph("All faults are **detectable**.")
    >>> doc.table(["fault", "ARRs"], [["f1", "ARR4"]])
    >>> print(doc.to_markdown().splitlines()[0])
    # Report
"""

from __future__ import annotations

import html
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

_INLINE = re.compile(r"(\*\*[^*]+\*\*|`[^`]+`|\*[^*\s][^*]*\*)")


@dataclass(frozen=True)
class Heading:
    """A section heading, level 1 (title) to 4."""

    text: str
    level: int
    anchor: str


@dataclass(frozen=True)
class Paragraph:
    """A paragraph of inline text."""

    text: str


@dataclass(frozen=True)
class Bullets:
    """A bullet list of inline text items."""

    items: tuple[str, ...]


@dataclass(frozen=True)
class Table:
    """A table: header cells and rows of cells (inline text); optional caption."""

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    caption: str | None = None
    align: tuple[str, ...] | None = None


@dataclass(frozen=True)
class Figure:
    """A PNG figure, ``path`` relative to the report directory, with a caption."""

    path: str
    caption: str
    width_pct: int = 100


@dataclass(frozen=True)
class Note:
    """A highlighted note; ``kind`` is ``"info"`` or ``"unavailable"``."""

    text: str
    kind: str = "info"


@dataclass(frozen=True)
class Code:
    """A preformatted block."""

    text: str


Block = Heading | Paragraph | Bullets | Table | Figure | Note | Code


def slug(text: str) -> str:
    """Return a GitHub-style anchor for a heading (``"ARR selection"`` -> ``"arr-selection"``)."""
    s = re.sub(r"[^\w\- ]", "", text.lower()).strip()
    return re.sub(r"[\s]+", "-", s)


@dataclass
class Document:
    """An ordered list of blocks with a title; render with :meth:`to_markdown`/:meth:`to_html`."""

    title: str
    blocks: list[Block] = field(default_factory=list)

    def heading(self, text: str, level: int = 2) -> None:
        """Append a heading (level 2 = section, 3 = subsection)."""
        self.blocks.append(Heading(text, level, slug(text)))

    def paragraph(self, text: str) -> None:
        """Append a paragraph."""
        self.blocks.append(Paragraph(text))

    def bullets(self, items: Sequence[str]) -> None:
        """Append a bullet list."""
        self.blocks.append(Bullets(tuple(items)))

    def table(self, header: Sequence[str], rows: Sequence[Sequence[Any]], *,
              caption: str | None = None, align: Sequence[str] | None = None) -> None:
        """Append a table; cells are converted with ``str``; ``align`` items are l, c or r."""
        self.blocks.append(Table(tuple(str(h) for h in header),
                                 tuple(tuple(str(c) for c in r) for r in rows),
                                 caption, tuple(align) if align else None))

    def figure(self, path: str, caption: str, *, width_pct: int = 100) -> None:
        """Append a figure (``path`` relative to the report directory)."""
        self.blocks.append(Figure(path, caption, width_pct))

    def note(self, text: str, *, kind: str = "info") -> None:
        """Append a note (``kind="unavailable"`` for a section that could not be built)."""
        self.blocks.append(Note(text, kind))

    def code(self, text: str) -> None:
        """Append a preformatted block."""
        self.blocks.append(Code(text))

    # -- rendering ----------------------------------------------------------------------------

    def toc(self) -> list[Heading]:
        """The level-2 headings, in order."""
        return [b for b in self.blocks if isinstance(b, Heading) and b.level == 2]

    def to_markdown(self) -> str:
        """Render as Markdown."""
        out = [f"# {self.title}", ""]
        toc = self.toc()
        if toc:
            out += ["Contents: " + " · ".join(f"[{h.text}](#{h.anchor})" for h in toc), ""]
        for b in self.blocks:
            if isinstance(b, Heading):
                out += ["#" * b.level + " " + b.text, ""]
            elif isinstance(b, Paragraph):
                out += [b.text, ""]
            elif isinstance(b, Bullets):
                out += [f"- {item}" for item in b.items] + [""]
            elif isinstance(b, Table):
                if b.caption:
                    out += [f"*{b.caption}*", ""]
                out.append("| " + " | ".join(_md_cell(h) for h in b.header) + " |")
                aligns = b.align or ("l",) * len(b.header)
                out.append("|" + "|".join({"l": "---", "c": ":---:", "r": "---:"}[a]
                                          for a in aligns) + "|")
                out += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in b.rows]
                out.append("")
            elif isinstance(b, Figure):
                out += [f"![{b.caption}]({b.path})", "", f"*{b.caption}*", ""]
            elif isinstance(b, Note):
                prefix = "**Unavailable:** " if b.kind == "unavailable" else "**Note:** "
                out += [f"> {prefix}{b.text}", ""]
            elif isinstance(b, Code):
                out += ["```", b.text.rstrip("\n"), "```", ""]
        return "\n".join(out).rstrip("\n") + "\n"

    def to_html(self) -> str:
        """Render as one HTML page (figures by relative path)."""
        body: list[str] = [f"<h1>{html.escape(self.title)}</h1>"]
        toc = self.toc()
        if toc:
            links = " · ".join(f'<a href="#{h.anchor}">{html.escape(h.text)}</a>' for h in toc)
            body.append(f'<p class="toc">Contents: {links}</p>')
        for b in self.blocks:
            if isinstance(b, Heading):
                body.append(f'<h{b.level} id="{b.anchor}">{_inline_html(b.text)}</h{b.level}>')
            elif isinstance(b, Paragraph):
                body.append(f"<p>{_inline_html(b.text)}</p>")
            elif isinstance(b, Bullets):
                items = "".join(f"<li>{_inline_html(i)}</li>" for i in b.items)
                body.append(f"<ul>{items}</ul>")
            elif isinstance(b, Table):
                aligns = b.align or ("l",) * len(b.header)
                style = {"l": "left", "c": "center", "r": "right"}
                cap = f"<caption>{_inline_html(b.caption)}</caption>" if b.caption else ""
                head = "".join(f'<th style="text-align:{style[a]}">{_inline_html(h)}</th>'
                               for h, a in zip(b.header, aligns))
                rows = "".join(
                    "<tr>" + "".join(f'<td style="text-align:{style[a]}">{_inline_html(c)}</td>'
                                     for c, a in zip(r, aligns)) + "</tr>"
                    for r in b.rows)
                body.append(f"<table>{cap}<thead><tr>{head}</tr></thead>"
                            f"<tbody>{rows}</tbody></table>")
            elif isinstance(b, Figure):
                body.append(f'<figure><img src="{html.escape(b.path)}" '
                            f'style="max-width:{b.width_pct}%" alt="{html.escape(b.caption)}">'
                            f"<figcaption>{_inline_html(b.caption)}</figcaption></figure>")
            elif isinstance(b, Note):
                prefix = "Unavailable: " if b.kind == "unavailable" else "Note: "
                body.append(f'<div class="note {b.kind}"><b>{prefix}</b>'
                            f"{_inline_html(b.text)}</div>")
            elif isinstance(b, Code):
                body.append(f"<pre>{html.escape(b.text)}</pre>")
        return (
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(self.title)}</title><style>{_CSS}</style></head>\n<body>\n"
            + "\n".join(body) + "\n</body></html>\n"
        )


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _inline_html(text: str) -> str:
    parts = _INLINE.split(text)
    out = []
    for p in parts:
        if p.startswith("**") and p.endswith("**") and len(p) > 4:
            out.append(f"<b>{html.escape(p[2:-2])}</b>")
        elif p.startswith("`") and p.endswith("`") and len(p) > 2:
            out.append(f"<code>{html.escape(p[1:-1])}</code>")
        elif p.startswith("*") and p.endswith("*") and len(p) > 2:
            out.append(f"<i>{html.escape(p[1:-1])}</i>")
        else:
            out.append(_links(html.escape(p)))
    return "".join(out)


_LINK = re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)")


def _links(escaped: str) -> str:
    return _LINK.sub(lambda m: f'<a href="{m.group(2)}">{m.group(1)}</a>', escaped)


_CSS = """
body{font-family:-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;max-width:1100px;
margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1{border-bottom:2px solid #444}h2{border-bottom:1px solid #bbb;margin-top:2em}
table{border-collapse:collapse;margin:0.8em 0;font-size:0.92em}
th,td{border:1px solid #ccc;padding:3px 8px}th{background:#f0f0f0}
tbody tr:nth-child(even){background:#fafafa}
caption{caption-side:top;text-align:left;font-style:italic;padding-bottom:4px}
figure{margin:1em 0}figure img{border:1px solid #ddd}
figcaption{font-style:italic;font-size:0.9em;color:#444}
code{background:#f4f4f4;padding:0 3px;border-radius:3px}
pre{background:#f4f4f4;padding:8px;overflow-x:auto}
.note{border-left:4px solid #4a7ebb;background:#eef4fb;padding:6px 10px;margin:0.8em 0}
.note.unavailable{border-color:#c0392b;background:#fbeeee}
.toc{font-size:0.92em}
"""
