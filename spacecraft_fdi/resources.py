# SPDX-License-Identifier: Apache-2.0
"""Where the package's data (config/, launch/, package.xml) lives, installed or in a source tree.

Lookup order: the source tree next to this package (a checkout or an editable pip install), then
the ament index (``share/spacecraft_fdi`` of a colcon install), so the same code runs from a
checkout, a venv and ``ros2 run``.
"""

from __future__ import annotations

import re
import sys
from functools import lru_cache
from pathlib import Path

PACKAGE = "spacecraft_fdi"


@lru_cache(maxsize=1)
def share_dir() -> Path:
    """Return the directory holding ``config/``, ``launch/`` and ``package.xml``."""
    source = Path(__file__).resolve().parent.parent
    if (source / "package.xml").is_file() and (source / "config").is_dir():
        return source
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(PACKAGE))
    except Exception as exc:
        raise FileNotFoundError(
            f"cannot find the {PACKAGE} share directory: no source tree next to {__file__} "
            f"and the ament index has no '{PACKAGE}' (is AMENT_PREFIX_PATH set?)"
        ) from exc


def config_path(*parts: str) -> Path:
    """Return a path under the packaged ``config/`` directory (it need not exist)."""
    return share_dir().joinpath("config", *parts)


def packaged_model_path() -> Path:
    """Return the path of the packaged spacecraft model, ``config/models/deep_space_probe.yaml``."""
    return config_path("models", "deep_space_probe.yaml")


@lru_cache(maxsize=1)
def package_version() -> str:
    """Return the version in package.xml (the single source of the version)."""
    try:
        text = (share_dir() / "package.xml").read_text(encoding="utf-8")
    except (OSError, FileNotFoundError):
        from importlib.metadata import version

        return version(PACKAGE)
    match = re.search(r"<version>\s*([^<\s]+)\s*</version>", text)
    if match is None:
        from spacecraft_fdi.errors import ConfigError

        raise ConfigError(f"{share_dir() / 'package.xml'}: no <version> element")
    return match.group(1)


def install_kind() -> str:
    """``"ros"`` when this package was installed by colcon and found through the ament index
    (``AMENT_PREFIX_PATH``, :func:`share_dir`), else ``"pip"`` (a checkout, an editable or a
    wheel install into a venv): what to say when an optional dependency is missing.

    A colcon install is told by colcon's marker ``PREFIX/share/colcon-core/packages/
    spacecraft_fdi`` beside the share directory, or by the module living outside the running
    interpreter's prefix (the README's ROS venv, ``--system-site-packages``, runs the package
    from ``~/ws/install``).
    """
    source = Path(__file__).resolve().parent.parent
    if (source / "package.xml").is_file() and (source / "config").is_dir():
        return "pip"                      # a checkout or an editable install
    try:
        share = share_dir()
    except FileNotFoundError:
        return "pip"
    prefix = share.resolve().parent.parent
    if (prefix / "share" / "colcon-core" / "packages" / PACKAGE).is_file():
        return "ros"
    here = Path(__file__).resolve()
    return "pip" if here.is_relative_to(Path(sys.prefix).resolve()) else "ros"
