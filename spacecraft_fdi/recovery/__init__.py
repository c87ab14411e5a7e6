# SPDX-License-Identifier: Apache-2.0
"""Recovery: tables of rules from diagnoses to actions, and the engine that runs them.

``table.py`` (the file format and its validation), ``engine.py`` (:class:`RecoveryEngine`, fed
each :class:`~spacecraft_fdi.contract.FdiOutput`; the live node and replay run the same code).
ROS-free. Design notes: ``docs/recovery.md``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from spacecraft_fdi.recovery.engine import ACTION_SCHEMA, FiredAction, RecoveryEngine, run_table
from spacecraft_fdi.recovery.table import (
    ActionKind,
    RecoveryTable,
    load_recovery_table,
    recovery_table_path_for,
    table_for_interface,
)

if TYPE_CHECKING:
    from spacecraft_fdi.fdi.pipeline import Pipeline


def diagnosis_faults(pipe: Pipeline) -> tuple[str, ...]:
    """Every fault a diagnosis of ``pipe`` can name: the model's, then the sensor hypotheses."""
    model = tuple(pipe.model.faults)
    return (*model, *(f for f in pipe.faults if f not in model))


def table_for_pipeline(pipe: Pipeline, path: str | Path | None = None
                       ) -> RecoveryTable | None:
    """The recovery table of ``pipe``'s model (``path``, else the file beside the model:
    :func:`recovery_table_path_for`; ``None`` when there is none), checked against the
    pipeline's interface and faults.

    Raises:
        ConfigError: a bad table (one line naming file, line and rule).
    """
    p = Path(path) if path is not None else recovery_table_path_for(pipe.config.model)
    if path is None and not p.is_file():
        return None
    return table_for_interface(p, pipe.interface, diagnosis_faults(pipe))


__all__ = ["ACTION_SCHEMA", "ActionKind", "FiredAction", "RecoveryEngine", "RecoveryTable",
           "diagnosis_faults", "load_recovery_table", "recovery_table_path_for", "run_table",
           "table_for_interface", "table_for_pipeline"]
