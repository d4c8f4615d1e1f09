"""The ``shadelab`` command line: subcommands are the modules of shadelab/commands/.

Each module there defines NAME, HELP, ``add_arguments(parser)`` and ``run(args) -> int``.
Bad input ends with one line on stderr and exit status 2 (a traceback only with --debug).
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
import warnings

from .errors import unwrap_plugin_error

EXIT_USAGE = 2
DESCRIPTION = ("Physically based rendering with the lighting models, lights and shading "
               "algorithms of a graphics course, as Mitsuba 3 plugins.")


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (the problem, then where help is)."""

    def error(self, message):
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


def _commands():
    from . import commands
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda i: i.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        if hasattr(module, "NAME") and hasattr(module, "run"):
            yield module


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="shadelab", description=DESCRIPTION,
                     epilog="`shadelab` with no command renders the default scene.")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    for module in _commands():
        p = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                       help="show tracebacks")
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A library's warning (the IES reader's, a data reader's) as one line that names its
    subject, not Python's two lines with the module path and the source line."""
    print(f"shadelab: warning: {' '.join(str(message).split())}", file=file or sys.stderr)


def main(argv: list[str] | None = None) -> int:
    warnings.showwarning = _one_line_warning
    argv = sys.argv[1:] if argv is None else argv
    if not argv:
        argv = ["render"]            # `shadelab` alone renders the default scene
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "_run"):
        parser.print_help()
        return EXIT_USAGE
    try:
        return int(args._run(args) or 0)
    except Exception as e:           # a ShadelabError, or one Mitsuba wrapped in its own error
        error = unwrap_plugin_error(e)
        if error is None or args.debug:
            raise
        print(f"shadelab {args.command}: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as e:       # SIGINT, or SIGTERM via imageio.Interrupted: 128 + signal
        print(f"shadelab {args.command}: interrupted; {_what_was_kept(e)}", file=sys.stderr)
        return 128 + getattr(e, "signum", 2)


def _what_was_kept(e: BaseException) -> str:
    """The files an interrupt left (imageio.Interrupted.written), or a batch's account of the
    pairs it saved (``kept``, set by shadelab.batch; also behind a second Ctrl-C that cut its
    shutdown)."""
    chained = e
    while chained is not None:
        if getattr(chained, "kept", None):
            return chained.kept
        chained = chained.__context__
    written = getattr(e, "written", None)
    return f"wrote {', '.join(written)}" if written else "nothing was written"


if __name__ == "__main__":
    sys.exit(main())
