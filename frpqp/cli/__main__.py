"""``python -m frpqp.cli``: the ``frpqp`` command."""

import sys

from . import main

sys.exit(main())
