"""Command-line interface: ``mhrtrajopt <command> ...``.

Each command lives in its own module ``mhrtrajopt.cli.<command>`` exposing
``register(subparsers)`` and ``run(args) -> int``; the commands only parse
arguments, call one library function and print or write its result.

Exit status (every command):

* 0: the work ran and every check it reports passed;
* 1: a solve, a verification or a check failed (the message says which);
* 2: bad usage or input, found before any work started;
* 130: interrupted (Ctrl-C); finished work is kept, nothing half-written.

Set ``MHRTRAJOPT_TRACEBACK=1`` to see the Python traceback of an error.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from typing import Sequence

from mhrtrajopt.errors import InvalidInput, MhrError

__all__ = ["main", "COMMANDS", "EXIT_OK", "EXIT_FAILED", "EXIT_USAGE", "EXIT_INTERRUPTED"]

#: Command modules, in the order ``--help`` lists them.
COMMANDS = ("simulate", "solve", "calibrate", "compare", "map", "tune", "design", "reproduce")

#: Exit status: the work ran and every check it reports passed.
EXIT_OK = 0
#: Exit status: a solve, a verification or a check failed.
EXIT_FAILED = 1
#: Exit status: bad usage or input, found before any work started.
EXIT_USAGE = 2
#: Exit status: interrupted (Ctrl-C).
EXIT_INTERRUPTED = 130


def build_parser() -> argparse.ArgumentParser:
    from mhrtrajopt import __version__

    parser = argparse.ArgumentParser(
        prog="mhrtrajopt",
        description="Trajectory optimisation, simulation and control design for rotor-assisted hopping robots.",
        epilog="Exit status: 0 ok (every reported check passed); 1 a solve, verification or check failed; "
               "2 bad usage or input (refused before any work, nothing written); 130 interrupted (finished "
               "work kept). Set MHRTRAJOPT_TRACEBACK=1 to see tracebacks.",
    )
    parser.add_argument("--version", action="version", version=f"mhrtrajopt {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        module = importlib.import_module(f"mhrtrajopt.cli.{name}")
        cmd = module.register(sub)
        cmd.set_defaults(_run=module.run)
    return parser


def _error(command: str, message: str) -> None:
    print(f"mhrtrajopt {command}: error: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mhrtrajopt`` command; returns the exit status (see the module docstring).

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 ok, 1 failed, 2 bad input, 130 interrupted (argparse itself exits with 2 on bad usage).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    show_traceback = os.environ.get("MHRTRAJOPT_TRACEBACK", "") not in ("", "0")
    try:
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        print(f"mhrtrajopt {args.command}: interrupted; finished work was kept", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (InvalidInput, ValueError, TypeError) as err:
        if show_traceback:
            raise
        _error(args.command, str(err))
        return EXIT_USAGE
    except MhrError as err:
        if show_traceback:
            raise
        _error(args.command, str(err))
        return EXIT_FAILED
    except OSError as err:
        if show_traceback:
            raise
        where = f" ({err.filename})" if getattr(err, "filename", None) else ""
        _error(args.command, f"file system error{where}: {err.strerror or err}")
        return EXIT_FAILED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
