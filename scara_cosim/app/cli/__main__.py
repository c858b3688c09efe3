"""``python -m scara_cosim.app.cli``: the ``scara-cosim`` command."""

import sys

from scara_cosim.app.cli.program import main

sys.exit(main())
