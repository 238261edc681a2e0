"""Every option of every subcommand explains itself: help text, default, unit."""

from __future__ import annotations

import argparse

import pytest

from hasim.cli import build_parser, main


def _walk(parser, path):
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sub in a.choices.items():
                yield from _walk(sub, [*path, name])
        elif not isinstance(a, argparse._HelpAction | argparse._VersionAction):
            yield " ".join(path), parser, a


def _help_text(parser, action) -> str:
    fmt = parser._get_formatter()
    action_help = fmt._get_help_string(action)
    return fmt._expand_help(
        argparse.Action(
            action.option_strings,
            action.dest,
            help=action_help,
            default=action.default,
            choices=action.choices,
            type=action.type,
            metavar=action.metavar,
        )
    )


ACTIONS = list(_walk(build_parser(), ["hasim"]))


@pytest.mark.parametrize(
    "where,parser,action", ACTIONS, ids=[f"{w} {a.dest}" for w, _, a in ACTIONS]
)
def test_every_option_has_help_default_and_unit(where, parser, action):
    text = _help_text(parser, action)
    assert action.help, f"{where} {action.option_strings or action.dest}: no help"
    flag = isinstance(action, argparse._StoreTrueAction)
    if action.option_strings and not action.required and not flag:
        assert "default" in text, f"{where} {action.option_strings}: no default in {text!r}"
    if action.type is float:
        assert "[" in text and "]" in text, f"{where} {action.option_strings}: no [unit]"


def test_defaults_are_shown_with_their_values(capsys):
    with pytest.raises(SystemExit):
        main(["encounter", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "conflict-detection look-ahead [s] (default: 60.0)" in out
    assert "(default: saa1)" in out and "(default: 0)" in out  # --saa, --seed
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    assert "(default: 2d)" in " ".join(capsys.readouterr().out.split())
    with pytest.raises(SystemExit):
        main(["scenario", "build", "--help"])
    assert "(default: 3d)" in " ".join(capsys.readouterr().out.split())
