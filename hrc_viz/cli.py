"""What every command line of the project shares: a known error ends the command with ``error: ...`` and exit 2."""

from __future__ import annotations

import sys
from collections.abc import Callable


def run_command(action: Callable[[], int | None], *errors: type[Exception]) -> int:
    """Run ``action``; one of ``errors`` is printed as ``error: MESSAGE`` on stderr and gives exit status 2.

    Anything else is a bug and keeps its traceback.  ``action`` returns the
    exit status (``None`` means 0).
    """
    try:
        status = action()
    except errors as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0 if status is None else status
