"""The commands of scripts/: every verb of the table has its generated script, every script is a
verb of the table or one of the hand-written three, and each command answers ``--help``."""
from __future__ import annotations

import importlib.util
import shutil
import subprocess
from pathlib import Path

import pytest

from ev_climate_tools.commands import COMMANDS, HAND_WRITTEN, SCRIPTS_DIR, render, stale_scripts, write_scripts


def test_every_verb_has_its_script_and_every_script_is_a_verb() -> None:
    """No drift: the scripts are what the table generates (``python -m ev_climate_tools.commands --write``)."""
    assert {p.name for p in SCRIPTS_DIR.iterdir()} == set(COMMANDS) | set(HAND_WRITTEN)
    assert stale_scripts() == []


def test_a_missing_edited_or_unknown_script_is_found(tmp_path: Path) -> None:
    scripts = tmp_path / "scripts"
    shutil.copytree(SCRIPTS_DIR, scripts)
    (scripts / "echo").unlink()
    (scripts / "plot").write_text(render("plot").replace("bag_plot", "bag_plots"))
    (scripts / "stray").write_text("#!/usr/bin/env bash\n")
    assert stale_scripts(scripts) == ["echo", "plot", "stray"]


def test_write_makes_the_table_s_scripts_and_leaves_other_files_alone(tmp_path: Path) -> None:
    (tmp_path / "stray").write_text("a user's file\n")
    assert write_scripts(tmp_path) == list(COMMANDS)
    assert write_scripts(tmp_path) == []  # nothing differs any more
    assert (tmp_path / "stray").read_text() == "a user's file\n"
    assert all((tmp_path / verb).stat().st_mode & 0o111 for verb in COMMANDS)
    assert stale_scripts(tmp_path) == ["stray"]


@pytest.mark.parametrize("verb", sorted(COMMANDS))
def test_every_command_s_module_has_a_main(verb: str) -> None:
    spec = importlib.util.find_spec(COMMANDS[verb].module)
    assert spec is not None and spec.origin is not None, COMMANDS[verb].module
    assert "\ndef main(" in Path(spec.origin).read_text()


@pytest.mark.slow  # one process per command, each importing its tool
def test_every_script_answers_help_with_exit_0() -> None:
    # Set up once first: a rebuild of the workspace would speak on the first command's stderr.
    subprocess.run([str(SCRIPTS_DIR / "setup")], capture_output=True, check=True, timeout=1800)
    for verb in sorted(COMMANDS):
        result = subprocess.run([str(SCRIPTS_DIR / verb), "--help"], capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, f"scripts/{verb}: {result.stderr}"
        assert result.stdout.startswith("usage: "), f"scripts/{verb}: {result.stdout[:200]}"
        assert result.stderr == "", f"scripts/{verb}: {result.stderr}"
