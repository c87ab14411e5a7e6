# SPDX-License-Identifier: Apache-2.0
"""The package's on-disk cache: where it is, whether it may be used, entries, counters.

Model-agnostic mechanics only (the bottom layer: the standard library, nothing of the
package); what is stored and under which key is the callers' business
(``residuals/cache.py``: the residuals, the model summaries, the monitors' constants). An
entry is one JSON document ``{"key": KEY, ...payload}``, plain data: nothing read here is
ever compiled or executed, by this module or (by contract) by its callers.

Where: ``$SPACECRAFT_FDI_CACHE``, else ``$XDG_CACHE_HOME/spacecraft_fdi``, else
``~/.cache/spacecraft_fdi``; ``SPACECRAFT_FDI_CACHE=off`` (or ``0``, ``none``, ``false``,
``no``) turns it off. A new directory is created with mode 0700.

Trust: the directory must belong to the process's effective user and be neither group- nor
world-writable, and so must every entry file (opened without following a symlink, checked on
the open descriptor: no window between check and read). Otherwise one :class:`CacheWarning`
names the directory (or entry) and why, and the process runs uncached from then on: it
derives everything itself and never reads, writes or clears anything there. Anyone else who
can write the directory could otherwise choose what every later process loads.

Integrity: each entry file is ``SHA-256(body) + "\\n" + body``; a truncated, corrupt or
edited entry, or one whose stored key differs from the key asked for, is counted
(:attr:`CacheStats.corrupt`), deleted and rebuilt, never trusted. Entries are written
atomically (a temporary file in the same directory, fsync, ``os.replace``): a reader sees a
whole entry or none. A directory that cannot be created or written disables writing with one
counted :class:`CacheWarning`; it never fails the caller. The checksum guards against
accidents; the ownership check against other users; the user's own account is trusted as it
is for the installed package.

One process derives, the others wait (:func:`exclusive`): processes that miss the same entry
at once (a launch file starting several nodes on a fresh install, the test suite's workers)
would each derive it. The first takes an advisory lock (``flock``) on ``KIND-DIGEST.lock``
beside the entry; a process finding it held waits up to :data:`LOCK_WAIT_S` for it, then
reads the entry the holder wrote. A holder that dies releases the lock with its descriptor
(the kernel's doing), so a waiter then derives itself; one that takes longer than the wait is
not waited for further (counted, :attr:`CacheStats.lock_timeouts`). Without ``fcntl``, with
the cache off or untrusted, or when the lock file cannot be opened, every process derives as
before: the lock only ever saves work, never withholds it.

Example:
    >>> digest({"b": 1, "a": [1.5, "x"]}) == digest({"a": [1.5, "x"], "b": 1})
    True
    >>> why_untrusted(0o40777, 0, 0)
    'group/world-writable (mode 0777)'
    >>> why_untrusted(0o40700, 65534, 0)
    'owned by uid 65534, not by this process (uid 0)'
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import stat
import tempfile
import time
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ENV_VAR = "SPACECRAFT_FDI_CACHE"
"""Environment variable naming the cache directory (or ``off``)."""
_OFF = {"off", "0", "none", "false", "no"}
SUFFIX = ".json"
"""File name suffix of an entry: ``KIND-DIGEST.json``."""
LOCK_SUFFIX = ".lock"
"""File name suffix of an entry's lock (:func:`exclusive`): ``KIND-DIGEST.lock``."""
LOCK_WAIT_S = 600.0
"""Longest wait, in seconds, for another process deriving the same entry (:func:`exclusive`);
a derivation is bounded by its own time budget, well within it."""
LOCK_POLL_S = 0.05
"""Interval, in seconds, at which a waiting process tries the lock again."""


class CacheWarning(UserWarning):
    """The cache cannot be used or written (the process runs uncached, or stops writing)."""


@dataclass
class CacheStats:
    """Counters of this process's cache use (``--cache-info``, tests, the benchmark)."""

    hits: int = 0
    misses: int = 0
    writes: int = 0
    corrupt: int = 0
    """Entries refused (checksum, format, key, grammar) and rebuilt."""
    write_failures: int = 0
    warnings: int = 0
    disabled: bool = False
    """Set after the first failed write: no further writes are tried."""
    waited: int = 0
    """Entries another process was deriving when this one missed them (:func:`exclusive`)."""
    lock_timeouts: int = 0
    """Of those, waits given up after :data:`LOCK_WAIT_S` (this process derived itself)."""
    last: str = ""
    """``hit``, ``miss`` or ``off`` for the last residual derivation (``residuals/cache.py``)."""
    refused: dict[str, str] = field(default_factory=dict)
    """Directory -> why it is not trusted (ownership, mode): never used by this process."""

    def reset(self) -> None:
        """Back to a fresh process's state (tests)."""
        fresh = CacheStats()
        for name in self.__dataclass_fields__:
            setattr(self, name, getattr(fresh, name))


STATS = CacheStats()
"""This process's counters (one object for the process: reset, never replaced)."""


def cache_dir() -> Path | None:
    """The configured cache directory (``None``: turned off by ``$SPACECRAFT_FDI_CACHE``, or
    no home directory). Whether it may be used is :func:`usable_dir`."""
    env = os.environ.get(ENV_VAR)
    if env is not None and env.strip().lower() in _OFF:
        return None
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    try:
        base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    except (RuntimeError, KeyError):  # no home directory (a service account): no cache
        return None
    return base / "spacecraft_fdi"


def _euid() -> int:
    return os.geteuid() if hasattr(os, "geteuid") else -1


def why_untrusted(mode: int, uid: int, euid: int) -> str | None:
    """Why a directory or file with ``mode`` (``st_mode``) owned by ``uid`` must not be used by
    a process of effective uid ``euid`` (``None``: it may)."""
    if euid >= 0 and uid != euid:
        return f"owned by uid {uid}, not by this process (uid {euid})"
    if mode & (stat.S_IWGRP | stat.S_IWOTH):
        return f"group/world-writable (mode {stat.S_IMODE(mode):04o})"
    return None


def _warn(message: str) -> None:
    STATS.warnings += 1
    warnings.warn(message, CacheWarning, stacklevel=4)


def _refuse_dir(d: Path, why: str) -> None:
    """Mark ``d`` untrusted for the rest of the process; warn the first time."""
    key = str(d)
    if key in STATS.refused:
        return
    STATS.refused[key] = why
    _warn(f"{d}: cache not used ({why}); this process derives everything itself "
          f"and reads and writes nothing there (set {ENV_VAR} to a directory of your own, "
          "mode 0700)")


def usable_dir() -> Path | None:
    """:func:`cache_dir` when it may be used: ``None`` when the cache is off or the directory
    is untrusted (one :class:`CacheWarning` per directory and process). A directory that does
    not exist yet is returned (it is created, mode 0700, at the first write)."""
    d = cache_dir()
    if d is None or str(d) in STATS.refused:
        return None
    try:
        st = os.stat(d)
    except OSError:
        return d      # absent (or not reachable): nothing to read; a write tries to create it
    if not stat.S_ISDIR(st.st_mode):
        return d      # a write fails on it and warns (disabled)
    why = why_untrusted(st.st_mode, st.st_uid, _euid())
    if why is not None:
        _refuse_dir(d, why)
        return None
    return d


def digest(obj: Any) -> str:
    """SHA-256 of ``obj`` as canonical JSON (the entry name of a key)."""
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def entry_path(d: Path, kind: str, key: Any) -> Path:
    """The file of entry ``kind`` with ``key`` in directory ``d``."""
    return d / f"{kind}-{digest(key)}{SUFFIX}"


def _read_trusted(path: Path, d: Path) -> bytes | None:
    """The bytes of ``path``, opened without following a symlink and checked on the open
    descriptor (a regular file of ours, not group/world-writable); ``None`` when absent.
    An untrusted entry refuses the whole directory."""
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        return None
    except OSError:
        if os.path.islink(path):       # O_NOFOLLOW refused it (ELOOP)
            _refuse_dir(d, f"its entry {path.name} is a symbolic link")
        return None
    try:
        st = os.fstat(fd)
        why = why_untrusted(st.st_mode, st.st_uid, _euid())
        if not stat.S_ISREG(st.st_mode):
            why = "not a regular file"
        if why is not None:
            _refuse_dir(d, f"its entry {path.name} is {why}")
            return None
        with os.fdopen(fd, "rb") as f:
            fd = -1
            return f.read()
    except OSError:
        return None
    finally:
        if fd >= 0:
            os.close(fd)


def read_entry(kind: str, key: Any) -> dict[str, Any] | None:
    """The payload of entry ``kind`` for ``key`` (the stored document, ``key`` included), or
    ``None``: absent, cache off or untrusted, or refused (bad checksum or format, another key:
    counted, deleted)."""
    d = usable_dir()
    if d is None:
        return None
    path = entry_path(d, kind, key)
    raw = _read_trusted(path, d)
    if raw is None:
        return None
    head, sep, body = raw.partition(b"\n")
    payload: Any = None
    if sep and hashlib.sha256(body).hexdigest().encode("ascii") == head.strip():
        try:
            payload = json.loads(body.decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError):
            payload = None
    if not isinstance(payload, dict) or payload.get("key") != json.loads(json.dumps(key)):
        refuse_entry(kind, key)
        return None
    return payload


def refuse_entry(kind: str, key: Any) -> None:
    """Count entry ``kind``/``key`` as corrupt and delete it (it is rebuilt)."""
    STATS.corrupt += 1
    d = usable_dir()
    if d is None:
        return
    try:
        entry_path(d, kind, key).unlink()
    except OSError:
        pass


def write_entry(kind: str, key: Any, payload: dict[str, Any]) -> bool:
    """Write entry ``kind`` for ``key`` atomically; on an OS error warn once and stop
    writing for the process. Returns whether it was written."""
    d = usable_dir()
    if d is None or STATS.disabled:
        return False
    body = json.dumps({"key": key, **payload}, separators=(",", ":"),
                      allow_nan=False).encode("utf-8")
    data = hashlib.sha256(body).hexdigest().encode("ascii") + b"\n" + body
    path = entry_path(d, kind, key)
    tmp = None
    try:
        if not d.is_dir():
            d.mkdir(parents=True, mode=0o700)
            if usable_dir() is None:       # created by someone else in between, say
                return False
        fd, tmp = tempfile.mkstemp(prefix=f".{kind}-", suffix=".tmp", dir=d)  # mode 0600
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        STATS.write_failures += 1
        STATS.disabled = True
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        _warn(f"{d}: residual cache disabled ({exc.strerror or exc}); residuals are derived "
              f"in every process (set {ENV_VAR} to a writable directory)")
        return False
    STATS.writes += 1
    return True


@contextlib.contextmanager
def exclusive(kind: str, key: Any, *, wait_s: float | None = None) -> Iterator[bool]:
    """Hold entry ``kind``/``key``'s lock while deriving it (module docstring, "One process
    derives"). Yields whether another process held it first: the caller then reads the entry
    again (:func:`read_entry`) and derives only if it is still missing. Waits at most
    ``wait_s`` (default :data:`LOCK_WAIT_S`) seconds; yields ``False`` at once when no lock
    can be had (cache off or untrusted, no ``fcntl``, the file not openable).

    Example:
        >>> import os, tempfile
        >>> os.environ[ENV_VAR] = tempfile.mkdtemp()
        >>> with exclusive("demo", {"k": 1}) as waited:
        ...     waited
        False
        >>> del os.environ[ENV_VAR]
    """
    try:
        import fcntl
    except ImportError:       # not POSIX: every process derives, as without a lock
        yield False
        return
    d = usable_dir()
    fd = -1
    if d is not None and not STATS.disabled:
        try:
            if not d.is_dir():
                d.mkdir(parents=True, mode=0o700)
            if usable_dir() is not None:
                path = d / f"{kind}-{digest(key)}{LOCK_SUFFIX}"
                fd = os.open(path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) |
                             getattr(os, "O_CLOEXEC", 0), 0o600)
                st = os.fstat(fd)
                if not stat.S_ISREG(st.st_mode) or \
                        why_untrusted(st.st_mode, st.st_uid, _euid()) is not None:
                    os.close(fd)
                    fd = -1
        except OSError:
            if fd >= 0:
                os.close(fd)
            fd = -1
    if fd < 0:
        yield False
        return
    waited = False
    try:
        deadline = time.monotonic() + (LOCK_WAIT_S if wait_s is None else float(wait_s))
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if not waited:
                    waited = True
                    STATS.waited += 1
                if time.monotonic() >= deadline:
                    STATS.lock_timeouts += 1
                    break          # derive without the lock (the holder may write too)
                time.sleep(LOCK_POLL_S)
            except OSError:
                break              # a file system without flock: derive without it
        yield waited
    finally:
        os.close(fd)               # releases the lock


def cache_info(**extra: Any) -> dict[str, Any]:
    """Directory, whether it is used (and why not), entries (kind -> count), total bytes,
    this process's counters, and ``extra`` (the callers' versions)."""
    d = cache_dir()
    ok = usable_dir()
    entries: dict[str, int] = {}
    size = 0
    if ok is not None and ok.is_dir():
        for p in ok.glob(f"*{SUFFIX}"):
            kind = p.name.split("-", 1)[0]
            entries[kind] = entries.get(kind, 0) + 1
            try:
                size += p.stat().st_size
            except OSError:
                pass
    return {"dir": str(d) if d is not None else None, "enabled": ok is not None,
            "refused": STATS.refused.get(str(d)) if d is not None else None,
            **extra, "entries": entries, "bytes": size,
            "stats": {k: getattr(STATS, k) for k in ("hits", "misses", "writes", "corrupt",
                                                     "write_failures", "warnings", "waited",
                                                     "lock_timeouts")}}


def clear_cache() -> int:
    """Delete every entry (and stray temporary files) of a trusted directory; return how many
    files were removed (0 for an untrusted one, which is left alone)."""
    d = usable_dir()
    n = 0
    if d is None or not d.is_dir():
        return 0
    for p in [*d.glob(f"*{SUFFIX}"), *d.glob(f"*{LOCK_SUFFIX}"), *d.glob(".*.tmp")]:
        try:
            p.unlink()
            n += 1
        except OSError:
            pass
    return n


__all__ = [
    "ENV_VAR",
    "LOCK_POLL_S",
    "LOCK_SUFFIX",
    "LOCK_WAIT_S",
    "STATS",
    "SUFFIX",
    "CacheStats",
    "CacheWarning",
    "cache_dir",
    "cache_info",
    "clear_cache",
    "digest",
    "entry_path",
    "exclusive",
    "read_entry",
    "refuse_entry",
    "usable_dir",
    "why_untrusted",
    "write_entry",
]
