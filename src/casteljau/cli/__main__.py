"""``python -m casteljau.cli``: the ``casteljau`` command."""

import sys

from . import main

sys.exit(main())
