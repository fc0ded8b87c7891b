"""``python -m gsh_pypde`` runs the command line interface."""

import sys

from ._console import main

sys.exit(main())
