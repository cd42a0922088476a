"""What every command line of the project shares: a known error ends the command with ``error: ...`` and exit 2.

Output piped into a reader that stops early (``... | head``) ends the
command quietly with exit 141, as other command-line tools do on SIGPIPE,
instead of a traceback.
"""

from __future__ import annotations

import os
import select
import sys
from collections.abc import Callable

EXIT_PIPE = 141  # 128 + SIGPIPE: what a shell reports for a tool whose reader went away


def run_command(action: Callable[[], int | None], *errors: type[Exception]) -> int:
    """Run ``action``; one of ``errors`` is printed as ``error: MESSAGE`` on stderr and gives exit status 2.

    Anything else is a bug and keeps its traceback, except a closed standard
    output (exit :data:`EXIT_PIPE`, nothing printed).  ``action`` returns the
    exit status (``None`` means 0).
    """
    try:
        status = action()
        sys.stdout.flush()  # inside the try: a reader gone away shows here, not at interpreter exit
    except errors as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        if not _stdout_closed():
            raise  # another pipe or socket (a robot's, a browser's): a real error
        return EXIT_PIPE
    return 0 if status is None else status


def _stdout_closed() -> bool:
    """Whether standard output's reader has gone away; if so, point it at the null device.

    A pipe with no reader polls as an error on its write end.  Python would
    otherwise try to flush the unwritten output again at exit and print
    "Exception ignored ... BrokenPipeError".
    """
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, ValueError, OSError):
        return False  # not a real file (a test's capture): nothing to silence
    poller = select.poll()
    poller.register(fd, select.POLLOUT)
    if not any(events & (select.POLLERR | select.POLLHUP) for _, events in poller.poll(0)):
        return False
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    os.close(devnull)
    return True
