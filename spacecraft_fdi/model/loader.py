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

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from spacecraft_fdi.errors import ModelError
from spacecraft_fdi.model.expr import ExprSyntaxError, names_in, parse_equality
from spacecraft_fdi.model.model import FULL_LEVEL, Equation, Model, make_equation
from spacecraft_fdi.resources import packaged_model_path

_TOP_KEYS = {"name", "description", "parameters", "signals", "faults", "levels", "default_level",
             "equations"}
_SIGNAL_KEYS = ("unknown", "measured", "inputs")
_EQ_KEYS = {"id", "group", "lhs", "expr", "note"}
_LINE = "__line__"
_RESERVED = {"der", "integral", "t"}


class _LineLoader(yaml.SafeLoader):
    """A safe YAML loader that records the line of every mapping under ``__line__``."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        mapping = super().construct_mapping(node, deep=deep)
        mapping[_LINE] = node.start_mark.line + 1
        return mapping


def read_yaml(path: Path, *, error: type[Exception] = ModelError) -> Any:
    """Read a YAML file with line numbers recorded on mappings (key ``__line__``)."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        return yaml.load(text, Loader=_LineLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f":{mark.line + 1}:{mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise error(f"{path}{where}: not valid YAML: {problem}") from None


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
        eq = _equation(raw, index, src, signal_set, fault_set, param_set)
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
) -> Equation:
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
    try:
        left, right = parse_equality(expr)
    except ExprSyntaxError as exc:
        raise ModelError(f"{where}: {exc} in {expr!r}") from None
    names = names_in(left - right)
    for n in sorted(names):
        if n not in signals and n not in faults and n not in params:
            raise ModelError(f"{where}: unknown name '{n}' in {expr!r} "
                             "(not a declared signal, fault or parameter)")
    if lhs not in signals:
        cls = "a fault" if lhs in faults else "a parameter" if lhs in params else "undeclared"
        raise ModelError(f"{where}: lhs '{lhs}' must be a signal ({cls})")
    if lhs not in names:
        raise ModelError(f"{where}: lhs '{lhs}' does not appear in its expr {expr!r}")
    if not (names & (signals | faults)) - {lhs}:
        raise ModelError(f"{where}: relates '{lhs}' to nothing else (no other signal or fault)")
    return make_equation(eq_id=eq_id, group=group, lhs=lhs, expr=expr, left=left, right=right,
                         signals=signals, faults=faults, parameters=params)
