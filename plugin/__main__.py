"""``python -m sketchdeform``: the command line (see ``sketchdeform.cli``)."""
import sys

from .cli import main

sys.exit(main())
