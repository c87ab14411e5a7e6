"""Output helpers shared by the subcommands."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from spacecraft_fdi.errors import ConfigError


def write_json(dest: str, doc: Any) -> Path | None:
    """Write ``doc`` as indented JSON to ``dest`` (``-`` = stdout; parent dirs are created).

    Returns the path written, or ``None`` for stdout.

    Raises:
        ConfigError: the file cannot be written (the message names it).
    """
    text = json.dumps(doc, indent=2) + "\n"
    if dest == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
        return None
    path = Path(dest)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write JSON: {exc.strerror or exc}") from None
    return path
