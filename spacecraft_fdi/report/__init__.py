# SPDX-License-Identifier: Apache-2.0
"""The report: the paper's figures and tables regenerated and extended (``spacecraft-fdi report``).

:func:`build_report` writes ``report.md``, ``report.html``, ``report.json`` and ``figures/*.png``
into one self-contained directory (``docs/report.md`` describes every section).

Example (skipped in the doctest run: it simulates, replays and plots case 1, about a minute):
    >>> from spacecraft_fdi.report import build_report
    >>> build_report(out_dir="report", cases=["case1"], duration=600)  # doctest: +SKIP
    PosixPath('report/report.md')
"""

from __future__ import annotations

from spacecraft_fdi.report.build import FIGURES_DIR, build_report

__all__ = ["FIGURES_DIR", "build_report"]
