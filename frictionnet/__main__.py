"""``python -m frictionnet`` runs the CLI (Ctrl-C while it starts: exit 130, one line)."""

import sys

try:
    from .cli import main
except KeyboardInterrupt:
    sys.stderr.write("frictionnet: interrupted\n")
    sys.exit(130)

sys.exit(main())
