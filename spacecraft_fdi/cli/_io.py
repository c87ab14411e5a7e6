# SPDX-License-Identifier: Apache-2.0
"""Output and option helpers shared by the subcommands.

Every writer turns an ``OSError`` at its write site (full disk, missing directory, permission)
into a one-line :class:`~spacecraft_fdi.errors.FdiError` naming the path: :func:`write_json`
here, the selection, thresholds, report and MCAP writers in their subcommands.
:func:`check_finite_options` refuses ``inf``/``nan`` given to any numeric option (argparse's
``float`` accepts them).

Outputs never land on the package's own files. :func:`check_output` (files) and
:func:`check_output_dir` (report and campaign directories), called by every subcommand on
every output path before it computes anything, refuse a path

* inside the package's ``config/`` directory, however it is spelled (``..``, a symlink
  anywhere on the way: the path is resolved), unless the command installs a packaged file on
  purpose (``select --install-default``, ``calibrate --out``, which writes the packaged
  thresholds files by their own paths);
* that *is* a packaged file under another name: same ``st_dev`` and ``st_ino`` as any file
  under ``config/`` (a hard link, ``ln config/selection.yaml hl.yaml``, which resolving the
  path cannot see; opening it for writing would overwrite the packaged file through the
  link), even for the commands above.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path
from typing import Any

from spacecraft_fdi.errors import ConfigError

MAX_SCANNED_FILES = 100_000
"""Most files of an existing output directory :func:`check_output_dir` compares with the
packaged files (a larger directory is refused: give a new or smaller one)."""


def write_json(dest: str, doc: Any) -> Path | None:
    """Write ``doc`` as indented JSON to ``dest`` (``-`` = stdout; parent dirs are created).

    Returns the path written, or ``None`` for stdout.

    Raises:
        ConfigError: the file cannot be written (the message names it).
    """
    text = json.dumps(doc, indent=2) + "\n"
    if dest == "-":
        try:
            sys.stdout.write(text)
            sys.stdout.flush()
        except OSError as exc:
            raise ConfigError(f"<stdout>: cannot write JSON: {exc.strerror or exc}") from None
        return None
    path = Path(dest)
    check_output(path, "JSON output")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write JSON: {exc.strerror or exc}") from None
    return path


def check_finite_options(args: argparse.Namespace) -> None:
    """Refuse a parsed numeric option (or list of them) that is infinite or NaN.

    Raises:
        ConfigError: names the option, e.g. ``--rate must be a finite number, got inf``.
    """
    for dest, value in vars(args).items():
        values = value if isinstance(value, (list, tuple)) else [value]
        for v in values:
            if isinstance(v, float) and not math.isfinite(v):
                option = "--" + dest.replace("_", "-")
                raise ConfigError(f"{option} must be a finite number, got {v}")


def _config_dirs(config_dir: Path | None) -> list[Path]:
    from spacecraft_fdi.resources import config_path

    dirs = [config_path().resolve()]
    if config_dir is not None and config_dir.resolve() not in dirs:
        dirs.append(config_dir.resolve())
    return dirs


def packaged_identities(config_dir: Path | None = None) -> dict[tuple[int, int], Path]:
    """``(st_dev, st_ino)`` -> path of every regular file under the package's ``config/``
    (and ``config_dir``, when given)."""
    out: dict[tuple[int, int], Path] = {}
    for root in _config_dirs(config_dir):
        for path in root.rglob("*"):
            try:
                st = path.lstat()
            except OSError:
                continue
            if path.is_file() and not path.is_symlink():
                out.setdefault((st.st_dev, st.st_ino), path)
    return out


def check_output(dest: str | Path | None, option: str, *, packaged_ok: bool = False,
                 config_dir: Path | None = None, hint: str = "") -> None:
    """Refuse to write the output file ``dest`` onto the package's files (module docstring).

    Args:
        dest: The path given (``None`` or ``-``, stdout: nothing to check).
        option: The option that named it, for the message (``--out``).
        packaged_ok: The command may write inside ``config/`` (by the file's own path).
        config_dir: The package's config directory if not ``resources.config_path()``.
        hint: Appended to the "inside config/" message (what to give instead).

    Raises:
        ConfigError: one line naming the path, the packaged file and the option.
    """
    if dest is None or str(dest) == "-":
        return
    path = Path(dest)
    dirs = _config_dirs(config_dir)
    try:
        real = path.resolve()
    except (OSError, RuntimeError) as exc:   # a symlink loop
        raise ConfigError(f"{path}: {option}: cannot resolve the path ({exc})") from None
    try:
        st = os.stat(path)
    except OSError:
        st = None
    if st is not None:
        same = packaged_identities(config_dir).get((st.st_dev, st.st_ino))
        # allowed only by the packaged file's own name: not a hard link, nor a symlink to it
        own_name = not path.is_symlink() and real == same
        if same is not None and not (packaged_ok and own_name):
            raise ConfigError(f"{path}: {option}: is the packaged file {same} under another "
                              "name (same device and inode: a hard link or a symlink); writing "
                              "it would change the installed package; write elsewhere")
    if not packaged_ok:
        for root in dirs:
            if real == root or real.is_relative_to(root):
                raise ConfigError(f"{path}: {option}: is in the package's config directory "
                                  f"{root}; " + (hint or "write elsewhere"))


def check_output_dir(dest: str | Path, option: str) -> None:
    """Refuse an output directory inside the package's ``config/`` or holding a hard link to
    a packaged file (the files a command writes in it would overwrite it).

    Raises:
        ConfigError: one line naming the directory (and the file), the option.
    """
    path = Path(dest)
    check_output(path, option)
    if not path.is_dir():
        return
    ids = packaged_identities()
    for n, file in enumerate(path.rglob("*")):
        if n >= MAX_SCANNED_FILES:
            raise ConfigError(f"{path}: {option}: more than {MAX_SCANNED_FILES} entries, not "
                              "checked against the packaged files; give a new directory")
        try:
            st = file.stat()
        except OSError:
            continue
        same = ids.get((st.st_dev, st.st_ino))
        if same is not None and file.is_file():
            raise ConfigError(f"{file}: in the {option} directory, is the packaged file {same} "
                              "under another name (same device and inode: a hard link or a "
                              "symlink); writing there would change the installed package")
