"""``python -m localillum_cli``: the same as the ``localillum`` command."""

import sys

from localillum_cli.main import main

sys.exit(main())
