"""`python -m runtime` is the `auv` command; the launcher starts services this way."""

import sys

try:
    from runtime.cli import main

    status = main()
except KeyboardInterrupt:  # stopped while still starting up: no traceback for that
    status = 130
sys.exit(status)
