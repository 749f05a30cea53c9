"""``ankle-kin`` and ``python -m ankle_kin``: the signal policy first (:mod:`ankle_kin.signals`: SIGTERM
handled like Ctrl-C, each once, from the first moment, before the command line's own imports), then
:func:`ankle_kin.cli.main`, which keeps it to the end."""

from __future__ import annotations

import os
import sys


def main() -> None:
    try:
        from .signals import terminate_as_interrupt

        terminate_as_interrupt(sigint=True).__enter__()  # for the whole run (cli.main ends it)
        from .cli import main as run

        run()  # (leaves through sys.exit or os._exit)
    except KeyboardInterrupt as err:  # while importing: nothing started yet, nothing to clean up
        from .signals import Terminated  # (imported already, unless the signal cut that import short)

        terminated = isinstance(err, Terminated)
        sys.stderr.write(f"Error: {'terminated' if terminated else 'interrupted'}\n")
        sys.stderr.flush()
        os._exit(143 if terminated else 130)


if __name__ == "__main__":  # pragma: no cover
    main()
