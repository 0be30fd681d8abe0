"""``python -m trajopt``: see ``trajopt.cli``."""
import sys

from trajopt.cli import main

sys.exit(main())
