"""``python -m autonomy.cli``: the wildlive command without its installed script."""

import sys

from autonomy.cli import main

sys.exit(main())
