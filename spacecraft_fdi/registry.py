# SPDX-License-Identifier: Apache-2.0
"""Registries of named implementations: the mechanics behind every extension point.

An extension point (docs/ARCHITECTURE.md, "Extension points") is a small interface (a
``typing.Protocol``) beside its layer, and a :class:`Registry` of implementations by name
(the navigation2 style: a plug-in is named in a file and found by that name). Each layer's
interface module owns its registry (``detection/extensions.py``: residual tests and channel
checks; ``residuals/filters.py``: filter kinds; ``bag/codecs.py``: fast message codecs); this
module only holds the name -> entry table. A name is looked up **when the pipeline is built**,
never per tick: what the tick runs is the resolved object.

A name that is not registered is refused with one line listing the registered ones
(:class:`~spacecraft_fdi.errors.UnknownNameError`, a ``ValueError`` and a ``KeyError``). A
name registered twice is refused unless ``replace=True`` (a plug-in cannot shadow a built-in
by accident).

Example:
    >>> reg: Registry[int] = Registry("toy number")
    >>> reg.register("one", 1)
    >>> reg.lookup("one"), reg.names()
    (1, ('one',))
    >>> try:
    ...     reg.lookup("two", where="demo.yaml: numbers[0]")
    ... except UnknownNameError as exc:
    ...     print(exc)
    demo.yaml: numbers[0]: no toy number 'two' (registered: one)
"""

from __future__ import annotations

import re
from typing import Generic, TypeVar

from spacecraft_fdi.errors import OptionError, UnknownNameError

T = TypeVar("T")

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_./+-]*$")


class Registry(Generic[T]):
    """Name -> entry, in registration order.

    Args:
        what: What the entries are, for messages (``residual test``, ``filter kind``).
    """

    def __init__(self, what: str) -> None:
        self.what = what
        self._entries: dict[str, T] = {}

    def register(self, name: str, entry: T, *, replace: bool = False) -> None:
        """Add ``entry`` under ``name``.

        Raises:
            OptionError: a malformed name, or one already registered without ``replace``.
        """
        if not isinstance(name, str) or not _NAME.match(name):
            raise OptionError(f"{self.what}: a name is a word ([A-Za-z][A-Za-z0-9_./+-]*), "
                              f"got {name!r}")
        if name in self._entries and not replace:
            raise OptionError(f"{self.what} '{name}' is already registered (replace=True to "
                              "replace it)")
        self._entries[name] = entry

    def unregister(self, name: str) -> None:
        """Remove ``name`` (a no-op if absent): for tests that register a toy."""
        self._entries.pop(name, None)

    def lookup(self, name: str, *, where: str = "") -> T:
        """The entry of ``name``.

        Raises:
            UnknownNameError: not registered (one line: ``where``, the name, the registered
                names).
        """
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            pre = f"{where}: " if where else ""
            raise UnknownNameError(f"{pre}no {self.what} {name!r} (registered: "
                                   f"{', '.join(self._entries) or 'none'})") from None

    def get(self, name: str) -> T | None:
        """The entry of ``name``, or ``None``."""
        return self._entries.get(name)

    def names(self) -> tuple[str, ...]:
        """Registered names, in registration order."""
        return tuple(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries
