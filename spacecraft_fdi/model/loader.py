# SPDX-License-Identifier: Apache-2.0
"""Load and validate model files (format: ``docs/model-format.md``).

Every problem raises :class:`~spacecraft_fdi.errors.ModelError` naming the file, the line and
the equation id (and the column, for syntax errors).

Example:
    >>> from spacecraft_fdi.model import load_model
    >>> model = load_model()                      # the packaged deep_space_probe model
    >>> model.equation("C1").expr
    'g1 = wx + f1'
    >>> len(model.restrict("system").equations)
    17
"""

from __future__ import annotations

import copy
import hashlib
import math
import threading
from collections import OrderedDict
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from spacecraft_fdi.errors import ModelError
from spacecraft_fdi.model.model import FULL_LEVEL, Equation, Model, make_equation
from spacecraft_fdi.resources import packaged_model_path

_TOP_KEYS = {"name", "description", "parameters", "signals", "faults", "levels", "default_level",
             "equations"}
_SIGNAL_KEYS = ("unknown", "measured", "inputs")
_EQ_KEYS = {"id", "group", "lhs", "expr", "note"}
_LINE = "__line__"
LINE_KEY = _LINE
"""The key under which :func:`read_yaml` records a mapping's line number (reserved)."""
_RESERVED = {"der", "integral", "t"}


MAX_YAML_BYTES = 16 * 1024 * 1024
"""Largest YAML file read, bytes (the packaged files are a few kB; /dev/zero must not hang)."""

MAX_YAML_ALIASES = 100
"""Most aliases (``*name``) one YAML document may use."""

MAX_YAML_EXPANDED_NODES = 100_000
"""Most nodes a YAML document may hold once its aliases are expanded (billion laughs)."""

MAX_YAML_DEPTH = 64
"""Deepest nesting of collections in a YAML document (deeper would hit Python's recursion)."""


if TYPE_CHECKING:
    _ChecksBase = yaml.SafeLoader
else:
    _ChecksBase = object


class _Checks(_ChecksBase):
    """The checks of :class:`_LineLoader` (composer and constructor overrides), shared by the
    loaders whatever parses the events (PyYAML's Python parser, or libyaml's)."""

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node:
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_YAML_ALIASES:
                mark = self.peek_event().start_mark
                raise yaml.composer.ComposerError(
                    None, None, f"more than {MAX_YAML_ALIASES} aliases (alias bomb?)", mark)
            return super().compose_node(parent, index)
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                mark = self.peek_event().start_mark
                raise yaml.composer.ComposerError(
                    None, None, f"nested deeper than {MAX_YAML_DEPTH} levels", mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def get_single_node(self) -> yaml.Node | None:
        node = super().get_single_node()
        if node is not None and self._aliases:
            _check_expansion(node)
        return node

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, yaml.MappingNode):
            first: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                if key == _LINE:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"key '{_LINE}' is reserved (line numbers)",
                        key_node.start_mark)
                try:
                    line = first.get(key)
                except TypeError:
                    continue  # unhashable: the base class raises its own error
                if line is not None:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {key!r} (first on line {line})",
                        key_node.start_mark)
                first[key] = key_node.start_mark.line + 1
        mapping = super().construct_mapping(node, deep=deep)
        mapping[_LINE] = node.start_mark.line + 1
        return mapping


class _LineLoader(_Checks, yaml.SafeLoader):
    """A hardened safe YAML loader that records the line of every mapping under ``__line__``.

    Besides the line numbers it refuses, with a ``yaml.MarkedYAMLError`` carrying the position:
    a key repeated in one mapping (at any depth; YAML requires unique keys, PyYAML would keep
    the last one silently), more than :data:`MAX_YAML_ALIASES` aliases, an alias that expands
    the document past :data:`MAX_YAML_EXPANDED_NODES` nodes or refers to itself, and nesting
    deeper than :data:`MAX_YAML_DEPTH`. Aliases are legal and resolved as usual below those
    bounds; merge keys (``<<``) are not duplicates of the keys they merge.
    """

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._aliases = 0
        self._depth = 0


try:     # PyYAML built with libyaml (the PyPI wheels and python3-yaml are)
    from yaml.cyaml import CParser as _CParser
except ImportError:  # pragma: no cover - depends on the PyYAML build
    _CParser = None
_FastLineLoader: Any = None
if _CParser is not None:
    class _FastLineLoader(_Checks, yaml.composer.Composer, _CParser,  # type: ignore[no-redef]
                          yaml.constructor.SafeConstructor, yaml.resolver.Resolver):
        """:class:`_LineLoader` on libyaml's scanner and parser (``yaml.CParser``, when
        PyYAML was built with it): the Python composer, checks and constructor run on its
        events, so the result is the same, about 3 times sooner on the thresholds file.
        Only documents that load without error are taken from it: on any error
        :func:`read_yaml` loads again with :class:`_LineLoader`, so what is refused and
        the messages are PyYAML's."""

        def __init__(self, stream: str) -> None:
            _CParser.__init__(self, stream)
            yaml.composer.Composer.__init__(self)
            yaml.constructor.SafeConstructor.__init__(self)
            yaml.resolver.Resolver.__init__(self)
            self._aliases = 0
            self._depth = 0


def _check_expansion(root: yaml.Node) -> None:
    """Refuse a node graph whose alias expansion is too large or cyclic (no recursion)."""
    size: dict[int, int] = {}
    active: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        children: list[yaml.Node] = []
        if isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        elif isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        if done:
            active.discard(key)
            total = 1 + sum(size[id(c)] for c in children)
            if total > MAX_YAML_EXPANDED_NODES:
                raise yaml.composer.ComposerError(
                    None, None, f"aliases expand the document past {MAX_YAML_EXPANDED_NODES} "
                    "nodes (alias bomb?)", node.start_mark)
            size[key] = total
            continue
        if key in size:
            continue
        if key in active:
            raise yaml.composer.ComposerError(None, None, "an alias refers to a collection "
                                              "that contains it", node.start_mark)
        active.add(key)
        stack.append((node, True))
        stack.extend((c, False) for c in children if id(c) not in size)


def _utf8(data: bytes, path: Path, error: type[Exception]) -> str:
    """Decode ``data`` as UTF-8 (a leading BOM is allowed) or raise ``error`` naming the byte."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        pos = exc.start
        line = data.count(b"\n", 0, pos) + 1
        col = pos - (data.rfind(b"\n", 0, pos) + 1) + 1
        raise error(f"{path}:{line}:{col}: not UTF-8: byte 0x{data[pos]:02x} at byte offset "
                    f"{pos} ({exc.reason})") from None


def read_yaml(path: Path, *, error: type[Exception] = ModelError) -> Any:
    """Read a YAML file with line numbers recorded on mappings (key ``__line__``).

    Every YAML file spacecraft_fdi reads (model, scenario, simulator configuration, selection,
    thresholds) goes through here, so they share one set of checks, each a one-line ``error``
    naming the file (and the line and column where there is one): unreadable, larger than
    :data:`MAX_YAML_BYTES`, not UTF-8 (the byte and its offset), not YAML, a duplicate key, an
    alias bomb, or nesting too deep (see :class:`_LineLoader`).
    """
    return parse_yaml(read_bytes(path, error=error), path, error=error)


def read_bytes(path: Path, *, error: type[Exception] = ModelError) -> bytes:
    """The bytes of ``path`` (at most :data:`MAX_YAML_BYTES`), or ``error`` naming it."""
    try:
        with open(path, "rb") as handle:
            data = handle.read(MAX_YAML_BYTES + 1)
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror or exc}") from None
    if len(data) > MAX_YAML_BYTES:
        raise error(f"{path}: larger than {MAX_YAML_BYTES} bytes, not read")
    return data


PARSED_MEMO_ENTRIES = 16
"""Documents :func:`parse_yaml` keeps per process (least recently used first out)."""

PARSED_MEMO_MAX_BYTES = 128 * 1024
"""Largest file, bytes, whose parsed document :func:`parse_yaml` keeps (the packaged files
are 1-21 kB; with :data:`PARSED_MEMO_ENTRIES` this bounds what a long-running node keeps to
a few tens of MB even when every file it reads is near the limit)."""

_parsed: OrderedDict[tuple[str, bytes], Any] = OrderedDict()
_parsed_lock = threading.Lock()


def parse_yaml(data: bytes, path: Path, *, error: type[Exception] = ModelError) -> Any:
    """:func:`read_yaml` of bytes already read from ``path`` (which names them in errors):
    a caller that hashes a file parses the very bytes it hashed.

    A document parsed once is kept per process, keyed by its path and the SHA-256 of its
    bytes (so an edited file is parsed again), and each call returns a deep copy of it:
    building a pipeline reads the same thresholds file each time (its ~20 kB take ~14 ms to
    parse, ~0.7 ms to copy). Only documents that parsed are kept; an error is raised afresh.
    """
    if len(data) > MAX_YAML_BYTES:
        raise error(f"{path}: larger than {MAX_YAML_BYTES} bytes, not read")
    if len(data) > PARSED_MEMO_MAX_BYTES:
        return _parse_yaml(data, path, error)
    key = (str(path), hashlib.sha256(data).digest())
    with _parsed_lock:
        if key in _parsed:
            _parsed.move_to_end(key)
            doc = _parsed[key]
            return copy.deepcopy(doc)
    doc = _parse_yaml(data, path, error)
    with _parsed_lock:
        _parsed[key] = doc
        while len(_parsed) > PARSED_MEMO_ENTRIES:
            _parsed.popitem(last=False)
    return copy.deepcopy(doc)


def _parse_yaml(data: bytes, path: Path, error: type[Exception]) -> Any:
    text = _utf8(data, path, error)
    if _FastLineLoader is not None:
        try:
            return yaml.load(text, Loader=_FastLineLoader)  # noqa: S506 - safe constructor
        except (yaml.YAMLError, RecursionError, MemoryError, ValueError, TypeError):
            pass     # PyYAML's own loader below decides, with its messages
    try:
        return yaml.load(text, Loader=_LineLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, exc.position) + 1
        col = exc.position - (text.rfind("\n", 0, exc.position) + 1) + 1
        raise error(f"{path}:{line}:{col}: not valid YAML: {exc.reason} "
                    f"(character #x{exc.character:04x})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f":{mark.line + 1}:{mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        problem = " ".join(str(problem).split())
        raise error(f"{path}{where}: not valid YAML: {problem}") from None
    except (RecursionError, MemoryError):
        raise error(f"{path}: not read: the document is nested too deeply or too large") \
            from None


def strip_lines(value: Any) -> Any:
    """Return ``value`` without the ``__line__`` keys added by :func:`read_yaml`."""
    if isinstance(value, dict):
        return {k: strip_lines(v) for k, v in value.items() if k != _LINE}
    if isinstance(value, list):
        return [strip_lines(v) for v in value]
    return value


def load_model(path: str | Path | None = None) -> Model:
    """Load a model file; ``None`` loads the packaged ``deep_space_probe`` model.

    Raises:
        ModelError: the file cannot be read or is not a valid model (the message says where).
    """
    file = packaged_model_path() if path is None else Path(path)
    data = read_yaml(file)
    return model_from_dict(data, source=file)


def load_model_bytes(data: bytes, path: str | Path) -> Model:
    """:func:`load_model` of the bytes ``data`` read from ``path`` (the residual cache keys a
    model by the SHA-256 of the bytes it parses: both come from one read).

    Raises:
        ModelError: as :func:`load_model`.
    """
    file = Path(path)
    return model_from_dict(parse_yaml(data, file), source=file)


def model_from_dict(data: Any, *, source: Path | str = "<memory>") -> Model:
    """Build a validated :class:`Model` from parsed YAML (``source`` names it in errors)."""
    src = str(source)
    if not isinstance(data, dict):
        raise ModelError(f"{src}: a model file must be a mapping with keys {sorted(_TOP_KEYS)}")
    unknown_keys = set(data) - _TOP_KEYS - {_LINE}
    if unknown_keys:
        raise ModelError(f"{src}: unknown top-level key(s) {sorted(unknown_keys)} "
                         f"(allowed: {', '.join(sorted(_TOP_KEYS))})")
    for key in ("name", "signals", "faults", "equations"):
        if key not in data:
            raise ModelError(f"{src}: missing top-level key '{key}'")
    name = data["name"]
    if not isinstance(name, str) or not name:
        raise ModelError(f"{src}: 'name' must be a non-empty string")

    parameters = _parameters(data.get("parameters") or {}, src)
    signals = data["signals"]
    if not isinstance(signals, dict):
        raise ModelError(f"{src}: 'signals' must be a mapping with keys {list(_SIGNAL_KEYS)}")
    bad = set(signals) - set(_SIGNAL_KEYS) - {_LINE}
    if bad:
        raise ModelError(f"{src}: unknown signal class(es) {sorted(bad)} "
                         f"(allowed: {', '.join(_SIGNAL_KEYS)})")
    classes: dict[str, tuple[str, ...]] = {
        key: _name_list(signals.get(key) or [], f"signals.{key}", src) for key in _SIGNAL_KEYS
    }
    classes["faults"] = _name_list(data["faults"], "faults", src)
    classes["parameters"] = tuple(parameters)
    seen: dict[str, str] = {}
    for cls, names in classes.items():
        for n in names:
            if n in _RESERVED:
                raise ModelError(f"{src}: '{n}' in {cls} is a reserved name")
            if n in seen:
                where = "twice" if seen[n] == cls else f"in both {seen[n]} and {cls}"
                raise ModelError(f"{src}: name '{n}' is declared {where}")
            seen[n] = cls
    if not classes["measured"] and not classes["inputs"]:
        raise ModelError(f"{src}: the model has no known signals "
                         "(signals.measured, signals.inputs)")

    raw_eqs = data["equations"]
    if not isinstance(raw_eqs, list) or not raw_eqs:
        raise ModelError(f"{src}: 'equations' must be a non-empty list")
    signal_set = frozenset(classes["unknown"] + classes["measured"] + classes["inputs"])
    fault_set = frozenset(classes["faults"])
    param_set = frozenset(parameters)
    equations: list[Equation] = []
    ids: dict[str, int] = {}
    for index, raw in enumerate(raw_eqs):
        eq = _equation(raw, index, src, signal_set, fault_set, param_set, parameters)
        line = raw.get(_LINE, "?")
        if eq.id in ids:
            raise ModelError(f"{src}:{line}: equation {eq.id}: duplicate id "
                             f"(first defined on line {ids[eq.id]})")
        ids[eq.id] = line
        equations.append(eq)

    used_faults = set().union(*(e.faults for e in equations))
    for f in classes["faults"]:
        if f not in used_faults:
            raise ModelError(f"{src}: fault '{f}' is never used in an equation")

    groups = {e.group for e in equations}
    levels = _levels(data.get("levels"), groups, src)
    first = next(iter(levels), FULL_LEVEL)
    default_level = data.get("default_level", first)
    if default_level != FULL_LEVEL and default_level not in levels:
        raise ModelError(f"{src}: default_level '{default_level}' is not a level "
                         f"(levels: {', '.join([*levels, FULL_LEVEL])})")
    if not levels:
        default_level = FULL_LEVEL
    return Model(
        name=name,
        path=Path(source) if isinstance(source, Path) else None,
        parameters=parameters,
        unknown=classes["unknown"],
        measured=classes["measured"],
        inputs=classes["inputs"],
        faults=classes["faults"],
        levels=levels,
        default_level=str(default_level),
        equations=tuple(equations),
    )


def _parameters(raw: Any, src: str) -> dict[str, float]:
    if not isinstance(raw, dict):
        raise ModelError(f"{src}: 'parameters' must be a mapping of name to number")
    out: dict[str, float] = {}
    for key, value in raw.items():
        if key == _LINE:
            continue
        if not isinstance(key, str) or not key.isidentifier():
            raise ModelError(f"{src}: parameter name {key!r} is not an identifier")
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not number or not math.isfinite(value):
            raise ModelError(f"{src}: parameter '{key}' must be a finite number, got {value!r}")
        out[key] = float(value)
    return out


def _name_list(raw: Any, what: str, src: str) -> tuple[str, ...]:
    if not isinstance(raw, list):
        raise ModelError(f"{src}: '{what}' must be a list of names")
    for n in raw:
        if not isinstance(n, str) or not n.isidentifier():
            raise ModelError(f"{src}: '{what}' holds {n!r}, which is not a valid name")
    return tuple(raw)


def _levels(raw: Any, groups: set[str], src: str) -> dict[str, tuple[str, ...]]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ModelError(f"{src}: 'levels' must map level names to lists of equation groups")
    out: dict[str, tuple[str, ...]] = {}
    for level, members in raw.items():
        if level == _LINE:
            continue
        if level == FULL_LEVEL:
            raise ModelError(f"{src}: level '{FULL_LEVEL}' is built in (every equation); "
                             "do not define it")
        names = _name_list(members, f"levels.{level}", src)
        missing = [g for g in names if g not in groups]
        if missing:
            raise ModelError(f"{src}: level '{level}' names group(s) {missing} that no equation "
                             f"has (groups: {', '.join(sorted(groups))})")
        out[str(level)] = names
    return out


def _equation(
    raw: Any,
    index: int,
    src: str,
    signals: frozenset[str],
    faults: frozenset[str],
    params: frozenset[str],
    values: Mapping[str, float] | None = None,
) -> Equation:
    from spacecraft_fdi.model.expr import (  # sympy: not needed to read YAML (read_yaml)
        ExprSyntaxError,
        derivative_names,
        names_in,
        parse_equality,
    )

    if not isinstance(raw, Mapping):
        raise ModelError(f"{src}: equations[{index}] must be a mapping with id, group, lhs, "
                         "expr")
    line = raw.get(_LINE, "?")
    eq_id = raw.get("id")
    if not isinstance(eq_id, str) or not eq_id:
        raise ModelError(f"{src}:{line}: equations[{index}] has no 'id'")
    where = f"{src}:{line}: equation {eq_id}"
    extra = set(raw) - _EQ_KEYS - {_LINE}
    if extra:
        raise ModelError(f"{where}: unknown field(s) {sorted(extra)} "
                         f"(allowed: {', '.join(sorted(_EQ_KEYS))})")
    for key in ("lhs", "expr"):
        if not isinstance(raw.get(key), str) or not raw[key].strip():
            raise ModelError(f"{where}: missing or empty '{key}'")
    group = raw.get("group", "default")
    if not isinstance(group, str) or not group:
        raise ModelError(f"{where}: 'group' must be a non-empty string")
    expr, lhs = raw["expr"], raw["lhs"].strip()
    shown = repr(expr) if len(expr) <= 80 else repr(expr[:77] + "...")
    try:
        left, right = parse_equality(expr)
    except ExprSyntaxError as exc:
        raise ModelError(f"{where}: {exc} in {shown}") from None
    names = names_in(left - right)
    constant = sorted(derivative_names(left - right) & params)
    if constant:
        raise ModelError(f"{where}: der() of parameter '{constant[0]}' in {shown} (parameters "
                         "are constants; differentiate a signal)")
    for n in sorted(names):
        if n not in signals and n not in faults and n not in params:
            raise ModelError(f"{where}: unknown name '{n}' in {shown} "
                             "(not a declared signal, fault or parameter)")
    if lhs not in signals:
        cls = "a fault" if lhs in faults else "a parameter" if lhs in params else "undeclared"
        raise ModelError(f"{where}: lhs '{lhs}' must be a signal ({cls})")
    if lhs not in names:
        raise ModelError(f"{where}: lhs '{lhs}' does not appear in its expr {shown}")
    if not (names & (signals | faults)) - {lhs}:
        raise ModelError(f"{where}: relates '{lhs}' to nothing else (no other signal or fault)")
    if values:
        for side in (left, right):
            reason = parameter_domain_error(side, values)
            if reason is not None:
                raise ModelError(f"{where}: {reason} in {shown}")
    return make_equation(eq_id=eq_id, group=group, lhs=lhs, expr=expr, left=left, right=right,
                         signals=signals, faults=faults, parameters=params)


def parameter_domain_error(expr: Any, values: Mapping[str, float]) -> str | None:
    """Why ``expr`` is not real once the parameters take ``values``, or ``None`` if it is.

    The expression language refuses number-only parts outside their real domain in the text
    (``log(-1)``, ``sqrt(2 - 3)``: ``model/expr.py``); a parameter is a name there, so
    ``log(a)`` with ``a: -1.0`` passed, the residuals held ``I*pi`` and replay ended on a
    complex number. Here every subexpression whose names are all parameters is evaluated in
    double precision with the parameters' values, and must be a finite real: a function of
    it (``log``, ``sqrt``, ``asin``, ``acos``...) in its domain, no division by zero, no
    overflow, no negative base to a fractional power. Then the equation with the values
    substituted must not simplify to ``zoo``, ``nan``, ``oo`` or ``I`` (``x/(a*x - x)`` with
    ``a: 1.0``). Subexpressions that hold a signal are not judged: their sign is the data's.

    Example:
        >>> import sympy as sp
        >>> a, x = sp.symbols("a x")
        >>> parameter_domain_error(sp.log(a) * x, {"a": -1.0})
        "'log(a)' is outside the function's real domain with a = -1"
        >>> parameter_domain_error(x / (a - 2), {"a": 2.0})
        "'1/(a - 2)' divides by zero with a = 2"
        >>> parameter_domain_error(sp.log(a * x), {"a": -1.0}) is None
        True
    """
    import sympy as sp

    symbols = {sp.Symbol(k): float(v) for k, v in values.items()}
    if not (expr.free_symbols & set(symbols)):
        return None
    memo: dict[Any, float | None] = {}
    stack: list[tuple[Any, bool]] = [(expr, False)]
    while stack:
        node, done = stack.pop()
        if node in memo:
            continue
        if not done:
            stack.append((node, True))
            stack.extend((a, False) for a in node.args if a not in memo)
            continue
        try:
            memo[node] = _parameter_value(node, symbols, memo)
        except _DomainError as exc:
            names = sorted(str(n) for n in node.free_symbols if n in symbols)
            shown = ", ".join(f"{n} = {values[n]:g}" for n in names)
            return f"'{_short(node)}' {exc} with {shown}"
    substituted = expr.xreplace({k: sp.Float(v) for k, v in symbols.items()})
    for bad in (sp.zoo, sp.nan, sp.oo, -sp.oo, sp.I):
        if substituted.has(bad):
            names = ", ".join(f"{n} = {values[str(n)]:g}" for n in
                              sorted(expr.free_symbols & set(symbols), key=str))
            return f"evaluates to {_short(substituted)} ({bad} is not a finite real number) " \
                f"with {names}"
    return None


class _DomainError(ValueError):
    pass


def _short(node: Any) -> str:
    text = str(node)
    return text if len(text) <= 60 else text[:57] + "..."


_FLOAT_FUNCS: dict[str, Callable[..., float]] = {
    "sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": math.asin, "acos": math.acos,
    "atan": math.atan, "atan2": math.atan2, "sinh": math.sinh, "cosh": math.cosh,
    "tanh": math.tanh, "exp": math.exp, "log": math.log, "Abs": abs,
}
"""Double-precision twins of the model language's functions, by sympy class name."""


def _parameter_value(node: Any, symbols: Mapping[Any, float],
                     memo: Mapping[Any, float | None]) -> float | None:
    """Double value of a node whose names are all parameters (``None``: it holds a signal, a
    derivative, or a function this check does not know)."""
    import sympy as sp

    if isinstance(node, sp.Symbol):
        return symbols.get(node)
    if isinstance(node, (sp.Number, sp.NumberSymbol)):
        return float(node) if node.is_real and node.is_finite else None
    args = [memo.get(a) for a in node.args]
    if not args or any(v is None for v in args):
        return None
    vals = [float(v) for v in args if v is not None]
    try:
        if isinstance(node, sp.Add):
            value: float | complex = math.fsum(vals)
        elif isinstance(node, sp.Mul):
            value = math.prod(vals)
        elif isinstance(node, sp.Pow):
            base, exponent = vals
            if base == 0.0 and exponent < 0:
                raise _DomainError("divides by zero")
            value = base ** exponent
        else:
            func = _FLOAT_FUNCS.get(type(node).__name__)
            if func is None:
                return None
            value = func(*vals)
    except _DomainError:
        raise
    except ZeroDivisionError:
        raise _DomainError("divides by zero") from None
    except OverflowError:
        raise _DomainError("overflows double precision") from None
    except ValueError:
        raise _DomainError("is outside the function's real domain") from None
    if isinstance(value, complex):
        raise _DomainError(f"is complex ({value:.6g})")
    if not math.isfinite(value):
        raise _DomainError(f"is {value}, not a finite real number")
    return float(value)
