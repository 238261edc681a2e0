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


# subcommands that simulate: the kernels are compiled (first run) or loaded before they start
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
    """The ``hasim`` parser and all its subcommand parsers: one help layout."""

    def __init__(self, *args, **kwargs):
        kwargs["formatter_class"] = HelpFormatter
        super().__init__(*args, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    from .. import __version__

    p = Parser(prog="hasim", description="Hybrid Airspace SIMulator")
    p.add_argument("--version", action="version", version=f"hasim {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    for name in SUBCOMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    from ..extras import MissingExtra

    args = build_parser().parse_args(argv)
    try:
        if args.command in SIMULATING:
            from ._common import warm_up_kernels

            warm_up_kernels()
        return int(args.func(args) or 0)
    except (UsageError, ValueError, FileNotFoundError, LookupError, MissingExtra) as e:
        print(f"hasim {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"hasim {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
