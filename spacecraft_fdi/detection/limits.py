# SPDX-License-Identifier: Apache-2.0
r"""The limits file: site overrides of the interface's plausibility ranges and monitor settings.

The ranges and monitor settings of a model's channels are declared in its interface file
(``config/interfaces/NAME.yaml``, ``range:`` and ``monitor:`` per field). A limits file, given
with ``FdiConfig.limits`` (``--limits``, parameter ``limits``), overrides them signal by signal
without editing the interface: a unit swapped for one with another full scale, a test bench.

A sample outside its signal's plausibility range is not a measurement: it is INVALID for the
tick, never enters a filter, and the residuals reading the signal re-warm once good values are
back, exactly as after a dropout (``FdiCore.stats['implausible']`` counts them). A torque of
1e308 N*m or a rate of 1e200 rad/s therefore cannot leave a filter state that keeps residuals
in FAULT for hundreds of seconds. Signals the file does not list get ``|value| <= 1e9``
(:data:`DEFAULT_ABS_LIMIT`): beyond that no SI spacecraft signal is physical, and squares stay
finite.

File format (YAML)::

    plausibility:            # model signal -> [lo, hi] in the signal's units
      g1: [-1.0, 1.0]        # rad/s
    monitors:                # optional: signal-level monitor settings (docs/detection.md)
      g1: {lsb: 0.0, rail: 0.02}

Example:
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "limits.yaml"
    >>> _ = f.write_text("plausibility:\n  g1: [-2.0, 2.0]\n")
    >>> load_limits(f).plausibility["g1"]
    (-2.0, 2.0)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from spacecraft_fdi.errors import ConfigError
from spacecraft_fdi.model.loader import read_yaml, strip_lines

DEFAULT_ABS_LIMIT = 1e9
"""Plausibility bound of signals the limits file does not list (signal units)."""


@dataclass(frozen=True)
class Limits:
    """A limits file (module docstring)."""

    plausibility: Mapping[str, tuple[float, float]]
    monitors: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    path: Path | None = None


def load_limits(path: str | Path) -> Limits:
    """Read a limits file.

    Raises:
        ConfigError: unreadable file, unknown key, or a range that is not ``[lo, hi]`` with
            finite ``lo < hi`` (the message names the file and the signal).
    """
    file = Path(path)
    raw = read_yaml(file, error=ConfigError)
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ConfigError(f"{file}: a limits file must be a mapping with keys plausibility, "
                          "monitors")
    data = strip_lines(raw)
    unknown = sorted(set(data) - {"plausibility", "monitors", "note"})
    if unknown:
        raise ConfigError(f"{file}: unknown key(s) {unknown} (allowed: plausibility, monitors, "
                          "note)")
    ranges: dict[str, tuple[float, float]] = {}
    pl = data.get("plausibility") or {}
    if not isinstance(pl, Mapping):
        raise ConfigError(f"{file}: 'plausibility' must map signal names to [lo, hi]")
    for name, rng in pl.items():
        ok = (isinstance(rng, list) and len(rng) == 2
              and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in rng))
        if not ok or not (math.isfinite(rng[0]) and math.isfinite(rng[1]) and rng[0] < rng[1]):
            raise ConfigError(f"{file}: plausibility.{name} must be [lo, hi] with finite "
                              f"lo < hi, got {rng!r}")
        ranges[str(name)] = (float(rng[0]), float(rng[1]))
    mon = data.get("monitors") or {}
    if not isinstance(mon, Mapping) or not all(isinstance(v, Mapping) for v in mon.values()):
        raise ConfigError(f"{file}: 'monitors' must map signal names to settings mappings")
    from spacecraft_fdi.detection.monitors import ChannelSettings

    for sig, settings in mon.items():   # checked at load: types, ranges, window bounds
        try:
            ChannelSettings(str(sig), **{str(k): v for k, v in settings.items()})
        except ConfigError as exc:
            raise ConfigError(f"{file}: monitors.{sig}: {str(exc).split(': ', 1)[-1]}") \
                from None
        except TypeError:
            raise ConfigError(f"{file}: monitors.{sig}: unknown setting(s) "
                              f"{sorted(map(str, settings))}") from None
    return Limits(plausibility=ranges, monitors={str(k): dict(v) for k, v in mon.items()},
                  path=file)
