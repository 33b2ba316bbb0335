"""``python -m ems.cli``: the ``ems`` command."""
import sys

from . import main

sys.exit(main())
