# SPDX-License-Identifier: Apache-2.0
"""Shared by the bench scripts: replace one section of bench/RESULTS.md, keeping the others."""

from __future__ import annotations

from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "RESULTS.md"


def write_section(heading: str, section: str, *, path: Path = RESULTS) -> Path:
    """Put ``section`` (starting with the ``## ...`` line ``heading``) into ``path``.

    A section runs from its heading to the next ``## `` heading; a new one is appended.
    """
    text = path.read_text(encoding="utf-8") if path.exists() else "# Benchmark results\n"
    start = text.find(heading)
    if start < 0:
        text = text.rstrip("\n") + "\n\n" + section
    else:
        end = text.find("\n## ", start + len(heading))
        tail = text[end + 1:] if end >= 0 else ""
        text = text[:start] + section + ("\n" + tail if tail else "")
    path.write_text(text, encoding="utf-8")
    return path
