"""Every ``scripts/<verb> ...`` shown in README.md and docs/*.md (code blocks and inline code) names a
command that exists, and its options parse: each ``--option`` is one of the verb's parser, and a
command line of a code block without placeholders (``FILE``, ``[...]``, ``A|B``, ``...``) parses as
a whole (inline code may show a part of one, e.g. ``scripts/graph --record``).

The verb's parser is the one its ``main`` builds (stopped at ``parse_args``): nothing runs."""
from __future__ import annotations

import argparse
import importlib
import re
import shlex
from dataclasses import dataclass
from pathlib import Path

import pytest

from ev_climate_plant.command_line import ArgumentParser
from ev_climate_tools.commands import COMMANDS, HAND_WRITTEN

ROOT = Path(__file__).resolve().parents[4]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
_VERB = re.compile(r"(?:^|(?<=[\s(=;&]))scripts/([A-Za-z0-9_.-]+)")
_INLINE = re.compile(r"`([^`]*scripts/[^`]*)`")
#: Where a shown command line ends: a comment, a redirection or the next command of a shell line.
_END = re.compile(r"\s(?:#|>|&&|;|\|\s*(?:head|tail|grep|less)\b)")
#: A token standing for a value the reader fills in: FILE, BAG_DIR, TOPIC[.FIELD], <id>, ...
_PLACEHOLDER = re.compile(r"^[A-Z][A-Z0-9_]*(\[[^\]]*\])?(\.\.\.)?$|<[^>]*>|\.\.\.|\|")
#: Synopsis notation: optional parts and alternatives.
_SYNOPSIS = re.compile(r"[\[\]]|\.\.\.|(?<!\S)\|(?!\S)")


@dataclass(frozen=True)
class Shown:
    """One command shown in the docs: where, the verb, what follows it, and whether it is a whole
    command line (a code block's) or may be a part of one (inline code)."""

    where: str
    verb: str
    rest: str
    whole: bool


def _code_lines(path: Path) -> list[tuple[int, str, bool]]:
    """(line number, text, whole) of the code in ``path``: fenced code lines (backslash continuations
    joined, comments dropped; whole) and inline code spans (not whole)."""
    found: list[tuple[int, str, bool]] = []
    lines = path.read_text().splitlines()
    in_fence, pending, start = False, "", 0
    for number, line in enumerate(lines, 1):
        if line.lstrip().startswith("```"):
            in_fence, pending = not in_fence, ""
            continue
        if in_fence:
            if not pending:
                start = number
            if line.rstrip().endswith("\\"):
                pending += line.rstrip()[:-1] + " "
                continue
            text, pending = pending + line, ""
            found.append((start, re.split(r"(?:^|\s)#", text, maxsplit=1)[0], True))
        else:
            found.extend((number, span.replace("\\|", "|"), False) for span in _INLINE.findall(line))
    return found


def shown_commands(paths: list[Path], relative_to: Path) -> list[Shown]:
    """Every ``scripts/<verb>`` in the code of ``paths``."""
    shown = []
    for path in paths:
        for number, text, whole in _code_lines(path):
            for match in _VERB.finditer(text):
                rest = _END.split(" " + text[match.end():], maxsplit=1)[0].strip()
                shown.append(Shown(f"{path.relative_to(relative_to)}:{number}", match.group(1), rest, whole))
    return shown


SHOWN = shown_commands(DOCS, ROOT)


class _Parser(Exception):
    """Raised by ``parse_args`` while capturing: carries the parser ``main`` built."""

    def __init__(self, parser: argparse.ArgumentParser) -> None:
        super().__init__(parser.prog)
        self.parser = parser


@pytest.fixture(scope="module")
def parsers() -> dict[str, argparse.ArgumentParser]:
    """Verb -> the parser its module's ``main`` builds (``main`` is stopped at ``parse_args``)."""

    def capture(self: argparse.ArgumentParser, *_args: object, **_kwargs: object) -> None:
        raise _Parser(self)

    found = {}
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(ArgumentParser, "parse_args", capture)
        for verb, command in COMMANDS.items():
            with pytest.raises(_Parser) as caught:
                importlib.import_module(command.module).main([])
            found[verb] = caught.value.parser
    return found


def _tokens(shown: Shown) -> list[str]:
    tokens = shlex.split(shown.rest)
    return tokens[:tokens.index("--ros-args")] if "--ros-args" in tokens else tokens


def test_the_docs_show_commands() -> None:
    """The extraction finds the documented commands (a broken pattern would check nothing)."""
    verbs = {s.verb for s in SHOWN}
    assert {"run-case-study", "graph", "echo", "record", "replay", "sweep", "validate", "test"} <= verbs
    assert sum(1 for s in SHOWN if s.verb in COMMANDS) > 40


def test_every_shown_verb_is_a_command() -> None:
    unknown = [f"{s.where}: scripts/{s.verb}" for s in SHOWN if s.verb not in COMMANDS and s.verb not in HAND_WRITTEN]
    assert unknown == []


def test_every_shown_option_is_an_option_of_its_command(parsers) -> None:
    wrong = []
    for s in SHOWN:
        if s.verb not in COMMANDS:
            continue
        options = {o for action in parsers[s.verb]._actions for o in action.option_strings}
        for token in _tokens(s):
            for option in re.findall(r"(?:^|[\[(|])(--[A-Za-z0-9][A-Za-z0-9-]*)", token):
                if option not in options:
                    wrong.append(f"{s.where}: scripts/{s.verb} {option} (options: {', '.join(sorted(options))})")
    assert wrong == []


def test_every_concrete_command_line_parses(parsers, capsys) -> None:
    """A code block's command line without placeholders is accepted by its parser as it stands."""
    refused, concrete = [], 0
    for s in SHOWN:
        tokens = _tokens(s) if s.verb in COMMANDS else []
        if (s.verb not in COMMANDS or not s.whole or _SYNOPSIS.search(s.rest)
                or any(_PLACEHOLDER.search(t) for t in tokens)):
            continue
        concrete += 1
        try:
            argparse.ArgumentParser.parse_args(parsers[s.verb], tokens)
        except SystemExit as stop:
            if stop.code != 0:  # 0: the line asks for --help
                refused.append(f"{s.where}: scripts/{s.verb} {s.rest}: {capsys.readouterr().err.strip()}")
    assert refused == []
    assert concrete >= 8


def test_a_misspelt_option_or_verb_in_the_docs_is_found(parsers, tmp_path: Path) -> None:
    """The checks above can fail: a page with a wrong option, a wrong value and a wrong verb."""
    page = tmp_path / "page.md"
    page.write_text("```bash\nscripts/echo /plant/cabin --count two   # a comment --not-an-option\n"
                    "scripts/graph --controler hierarchical \\\n  --rate 20\n```\n"
                    "Inline: `scripts/recod --out BAG_DIR`.\n")
    shown = shown_commands([page], tmp_path)
    assert shown == [Shown("page.md:2", "echo", "/plant/cabin --count two", True),
                     Shown("page.md:3", "graph", "--controler hierarchical    --rate 20", True),
                     Shown("page.md:6", "recod", "--out BAG_DIR", False)]
    graph_options = {o for a in parsers["graph"]._actions for o in a.option_strings}
    assert "--controler" not in graph_options and "--rate" in graph_options
    with pytest.raises(SystemExit) as stop:
        argparse.ArgumentParser.parse_args(parsers["echo"], _tokens(shown[0]))
    assert stop.value.code == 2
    assert "recod" not in COMMANDS
