# SPDX-License-Identifier: Apache-2.0
"""Interface files: the online side of a model (streams, topics, message fields, components).

``loader.py`` reads and checks them, ``fieldpath.py`` parses field paths, ``msgtypes.py`` holds
the message layouts they are checked against; the records themselves are in
:mod:`spacecraft_fdi.contract`. Format: ``docs/interface-format.md``. ROS-free.
"""

from spacecraft_fdi.interface.fieldpath import FieldPath, check_path, parse_path
from spacecraft_fdi.interface.loader import (
    FAULT_TYPES,
    check_against_model,
    interface_from_dict,
    interface_path_for,
    load_interface,
    packaged_interface,
)

__all__ = ["FAULT_TYPES", "FieldPath", "check_against_model", "check_path", "interface_from_dict",
           "interface_path_for", "load_interface", "packaged_interface", "parse_path"]
