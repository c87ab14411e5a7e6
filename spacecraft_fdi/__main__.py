# SPDX-License-Identifier: Apache-2.0
"""``python -m spacecraft_fdi`` runs the command line."""

import sys

from spacecraft_fdi.cli import main

sys.exit(main())
