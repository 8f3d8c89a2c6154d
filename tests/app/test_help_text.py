"""Every sub-command's options say what they are: help text, a unit for numbers, the default.

Walks the real parser (``arreg.app.cli.build_parser``) so a new option cannot slip in silently.
"""
from __future__ import annotations

import argparse
import re

import pytest

from arreg.app.cli import COMMANDS, build_parser

# what counts as a unit (or a dimensionless count's noun) in a numeric option's help
UNIT = re.compile(r"\b(m|mm|cm|s|ms|µs|us|Hz|fps|rad|deg|degrees|px|pixels|bytes|%|°|samples?|readings?|frames?|"
                  r"records?|rows?|birds?|seconds|metres|millimetres|count|times|index|number|seed|levels?|"
                  r"points?|cycles?|repeats?|folds?|stations?|threads?|workers?|processes|ratio|fraction|sigmas?|"
                  r"degree|order|per|x)\b|%%|°")


def leaf_parsers(parser: argparse.ArgumentParser, path=()):
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield " ".join(path), parser
        return
    for action in subs:
        for name, child in action.choices.items():
            yield from leaf_parsers(child, (*path, name))


def options_of(parser):
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction, argparse._VersionAction)):
            continue
        yield action


def _name(action) -> str:
    return "/".join(action.option_strings) or action.dest


LEAVES = dict(leaf_parsers(build_parser(None)))


@pytest.mark.parametrize("command", sorted(LEAVES))
def test_every_option_has_help(command):
    missing = [_name(a) for a in options_of(LEAVES[command]) if not a.help or a.help == argparse.SUPPRESS]
    assert not missing, f"arreg {command}: no help text for {missing}"


@pytest.mark.parametrize("command", sorted(LEAVES))
def test_numeric_options_name_their_unit(command):
    numeric = [a for a in options_of(LEAVES[command]) if a.option_strings and a.type is not None
               and (a.type in (int, float) or getattr(a.type, "__name__", "") in ("integer", "number"))]
    missing = [_name(a) for a in numeric if not UNIT.search(a.help or "")]
    assert not missing, f"arreg {command}: numeric options whose help names no unit: {missing}"


def _shows_default(action) -> bool:
    text = action.help or ""
    return "%(default)" in text or "default" in text.lower()


@pytest.mark.parametrize("command", sorted(LEAVES))
def test_defaults_are_shown(command):
    missing = [_name(a) for a in options_of(LEAVES[command])
               if a.option_strings and a.default not in (None, False, True, argparse.SUPPRESS, [])
               and not isinstance(a, (argparse._StoreTrueAction, argparse._StoreFalseAction, argparse._CountAction))
               and not _shows_default(a)]
    assert not missing, f"arreg {command}: options whose help does not show the default: {missing}"


def test_the_walk_sees_every_command():
    assert {c.split()[0] for c in LEAVES} == set(COMMANDS)


def test_one_spelling_for_no_progress():
    """``--quiet`` is the flag for "no progress display" everywhere; ``--no-progress`` an alias."""
    for command, parser in LEAVES.items():
        strings = {s for a in options_of(parser) for s in a.option_strings}
        if "--quiet" in strings or "--no-progress" in strings:
            quiet = next(a for a in options_of(parser) if "--quiet" in a.option_strings or "--no-progress" in a.option_strings)
            assert {"--quiet", "--no-progress"} <= set(quiet.option_strings), f"arreg {command}: {quiet.option_strings}"


# commands that produce no results to print: they run a device emulator until stopped
NO_RESULTS = {"emulate fob", "emulate plus"}


@pytest.mark.parametrize("command", sorted(set(LEAVES) - NO_RESULTS))
def test_commands_with_results_offer_json(command):
    strings = {s for a in options_of(LEAVES[command]) for s in a.option_strings}
    assert "--json" in strings, f"arreg {command} has no --json"
