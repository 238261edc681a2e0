"""The ``hasim`` command. Each subcommand lives in its own module with ``register(subparsers)``."""

from __future__ import annotations

import argparse
import importlib
import sys

# module names under hasim.cli; each defines register(subparsers) and sets func=...
SUBCOMMANDS = (
    "encounter",
    "train",
    "experiment",
    "scenario",
    "run",
    "validate",
    "encounters",
    "sweep",
    "results",
    "figures",
    "reproduce",
    "view",
    "export",
)


# subcommands that simulate: on a first run (numba's cache empty) the kernels are compiled
# before they start, with a notice
SIMULATING = frozenset(
    {"encounter", "train", "experiment", "run", "validate", "sweep", "reproduce"}
)


class UsageError(Exception):
    """A user error: printed without a traceback, exit status 2."""


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Descriptions as written; every option with a value shows its default."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if (
            "default" in text
            or action.default is None
            or action.default is argparse.SUPPRESS
            or action.default is False
            or not action.option_strings
            or action.required
        ):
            return text
        if isinstance(action.default, list | tuple):
            return f"{text} (default: {' '.join(str(x) for x in action.default)})"
        return f"{text} (default: %(default)s)"


class Parser(argparse.ArgumentParser):
    """The ``hasim`` parser and all its subcommand parsers: one help layout; ``--option=--``
    is "expected one argument" (argparse would drop the ``--`` and hand the command an empty
    list instead of calling the option's type)."""

    def __init__(self, *args, **kwargs):
        kwargs["formatter_class"] = HelpFormatter
        super().__init__(*args, **kwargs)

    def _get_values(self, action, arg_strings):
        if action.nargs is None and arg_strings == ["--"] and action.option_strings:
            raise argparse.ArgumentError(action, "expected one argument")
        return super()._get_values(action, arg_strings)


def build_parser() -> argparse.ArgumentParser:
    from .. import __version__

    p = Parser(prog="hasim", description="Hybrid Airspace SIMulator")
    p.add_argument("--version", action="version", version=f"hasim {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    for name in SUBCOMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return p


def _message(e: BaseException) -> str:
    """An error as text; an OSError as ``FILE: reason`` (what the system said, not a repr)."""
    if isinstance(e, OSError) and e.strerror and not str(e).startswith(str(e.filename)):
        return f"{e.filename}: {e.strerror}" if e.filename else e.strerror
    return str(e) or type(e).__name__


def main(argv: list[str] | None = None) -> int:
    """Run one command; bad input, a refused or failed file, an unavailable scenario, a
    missing extra: one ``hasim CMD: error: ...`` message on stderr and exit status 2, never a
    traceback."""
    from ..extras import MissingExtra

    args = build_parser().parse_args(argv)
    try:
        precheck = getattr(args, "precheck", None)
        if precheck is not None:  # bad output names are refused before any kernel compiles
            precheck(args)
        if args.command in SIMULATING and not getattr(args, "check", False):
            # a --check validates files only: it must not wait for the kernels
            from ._common import warm_up_kernels

            warm_up_kernels()
        return int(args.func(args) or 0)
    except (UsageError, ValueError, OSError, LookupError, MissingExtra) as e:
        print(f"hasim {args.command}: error: {_message(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"hasim {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
