"""``main``: parse, resolve the options, run the command, and turn every error into one line
and an exit code (0 success, 1 failure, 2 usage error, 130 SIGINT, 143 SIGTERM)."""

from __future__ import annotations

import signal
import sys
from collections.abc import Sequence

from ..errors import GrainshapeError, ParameterError
from ._bounds import check_options
from ._commands import COMMANDS
from ._console import Console
from ._options import command_of, option_words, resolve_options
from ._parser import UsageError, build_parser

__all__ = ["main"]


class Terminated(BaseException):
    """SIGTERM, raised like KeyboardInterrupt so that every output is rolled back."""


def _on_sigterm(signum, frame):  # noqa: ARG001 - signal handler signature
    raise Terminated()


_NEEDS_OUTPUT = ("analyze", "generate", "validate", "export", "sieve", "specimen")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code.

    SIGTERM is handled like SIGINT (every output folder is rolled back): exit 143 and 130.
    """
    import threading

    if threading.current_thread() is not threading.main_thread():
        return _main(argv)
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return _main(argv)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 2
        args = resolve_options(args, args.command)
        check_options(args, args.command, parser)
        if args.command in _NEEDS_OUTPUT and not args.output:
            raise UsageError(f"grainshape {args.command}: the option --output is required")
        console = Console(quiet=args.quiet, verbose=args.verbose)
        console.words = option_words(parser, args.command)
        return int(COMMANDS[args.command](args, console))
    except UsageError as exc:
        print(f"{exc}\nTry 'grainshape {argv[0] if argv else ''} --help'.".replace("  ", " "),
              file=sys.stderr)
        return 2
    except ParameterError as exc:
        if debug:
            raise
        print(f"error: {exc.worded(option_words(parser, command_of(argv, parser)))}",
              file=sys.stderr)
        return 2
    except GrainshapeError as exc:
        if debug:
            raise
        print(f"error: {exc.worded(option_words(parser, command_of(argv, parser)))}",
              file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted (SIGINT); output folders left as they were", file=sys.stderr)
        return 130
    except Terminated:
        print("terminated (SIGTERM); output folders left as they were", file=sys.stderr)
        return 143
    except Exception as exc:  # an unexpected failure: still one line unless --debug
        if debug:
            raise
        print(f"error: unexpected {type(exc).__name__}: {exc} (rerun with --debug for details)",
              file=sys.stderr)
        return 1
