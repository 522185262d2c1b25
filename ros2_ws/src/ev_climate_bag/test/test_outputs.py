"""The output rule (ev_climate_bag.outputs) on real folders, processes and signals, and the bag
tools that follow it (bag-to-csv, recover-bag)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from rclpy.serialization import serialize_message

from ev_climate_bag.bag_csv import export_csv
from ev_climate_bag.outputs import (
    MARKER,
    OutputError,
    StagedDir,
    check_names,
    check_out_file,
    clean_stale,
    new_subfolder,
    read_marker,
    write_out_file,
)
from ev_climate_bag.recovery import recover_bag
from ev_climate_bag.writer import BagWriter
from ev_climate_msgs.msg import CabinState

TOOL = 'test-tool'


def tree(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (relative path -> content): a byte-for-byte snapshot."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob('*')) if p.is_file()}


def publish(out: Path, files: dict[str, str], tool: str = TOOL) -> None:
    """A complete result of ``tool`` in ``out``, written the way every tool writes one."""
    with StagedDir(out, tool) as staged:
        staged.path.mkdir()
        for name, text in files.items():
            (staged.path / name).write_text(text)
        staged.commit()


def leftovers(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if '-staging-' in p.name)


def run_python(code: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-c', textwrap.dedent(code)], cwd=cwd, capture_output=True,
                          text=True, timeout=60)


def test_a_folder_with_a_file_of_the_user_is_refused_and_untouched(tmp_path: Path) -> None:
    out = tmp_path / 'out'
    out.mkdir()
    (out / 'notes.txt').write_text('mine')
    with pytest.raises(OutputError, match="--out: '.*out' is not empty and is not an earlier test-tool result"):
        StagedDir(out, TOOL)
    assert tree(out) == {'notes.txt': b'mine'} and leftovers(tmp_path) == []


def test_an_earlier_result_with_a_file_added_by_the_user_is_refused(tmp_path: Path) -> None:
    out = tmp_path / 'out'
    publish(out, {'a.csv': '1'})
    (out / 'notes.txt').write_text('mine')
    with pytest.raises(OutputError, match="also holds 'notes.txt', which test-tool did not write"):
        StagedDir(out, TOOL)
    assert (out / 'notes.txt').read_text() == 'mine'


def test_another_tools_result_is_refused(tmp_path: Path) -> None:
    out = tmp_path / 'out'
    publish(out, {'a.csv': '1'}, tool='other-tool')
    with pytest.raises(OutputError, match='not an earlier test-tool result'):
        StagedDir(out, TOOL)


def test_an_earlier_result_is_replaced_only_once_the_new_one_is_complete(tmp_path: Path) -> None:
    out = tmp_path / 'out'
    publish(out, {'a.csv': 'old', 'b.csv': 'old'})
    before = tree(out)
    with pytest.raises(ValueError), StagedDir(out, TOOL) as staged:  # a failing run
        staged.path.mkdir()
        (staged.path / 'a.csv').write_text('new, half')
        raise ValueError('the tool failed')
    assert tree(out) == before and leftovers(tmp_path) == []
    publish(out, {'a.csv': 'new'})
    assert set(tree(out)) == {'a.csv', MARKER} and (out / 'a.csv').read_text() == 'new'
    assert read_marker(out)['entries'] == ['a.csv'] and leftovers(tmp_path) == []


def test_an_empty_folder_is_used(tmp_path: Path) -> None:
    out = tmp_path / 'out'
    out.mkdir()
    publish(out, {'a.csv': '1'})
    assert (out / 'a.csv').read_text() == '1'


def test_a_symlinked_out_is_refused_and_its_target_untouched(tmp_path: Path) -> None:
    target = tmp_path / 'target'
    publish(target, {'a.csv': '1'})  # even a result of the same tool: the link is not followed
    before = tree(target)
    (tmp_path / 'link').symlink_to(target)
    with pytest.raises(OutputError, match="'.*link' is a symbolic link"):
        StagedDir(tmp_path / 'link', TOOL)
    assert tree(target) == before and (tmp_path / 'link').is_symlink()


@pytest.mark.parametrize('name, reason', [
    ('.', 'is the current directory'),
    ('..', 'is a parent of the current directory'),
    ('~', 'is the home directory'),
    ('/', 'is the filesystem root'),
])
def test_the_working_home_and_root_directories_are_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                           name: str, reason: str) -> None:
    home = tmp_path / 'home'
    work = home / 'projects' / 'work'
    work.mkdir(parents=True)
    monkeypatch.setenv('HOME', str(home))
    monkeypatch.chdir(work)
    with pytest.raises(OutputError, match=f"--out: '.*' {reason} "):
        StagedDir(os.path.expanduser(name), TOOL)
    assert sorted(p.name for p in home.rglob('*')) == ['projects', 'work']


def test_stale_staging_of_a_killed_process_is_removed_by_the_next_run(tmp_path: Path) -> None:
    killed = run_python(f"""
        import os, signal
        from ev_climate_bag.outputs import StagedDir
        staged = StagedDir('out', {TOOL!r})
        staged.path.mkdir()
        (staged.path / 'half.csv').write_text('half')
        os.kill(os.getpid(), signal.SIGKILL)
    """, tmp_path)
    assert killed.returncode == -signal.SIGKILL, killed.stderr
    stale = leftovers(tmp_path)
    assert len(stale) == 1 and stale[0].startswith(f'.out.{TOOL}-staging-')
    other_tool = tmp_path / f'.out.other-tool-staging-{stale[0].split("-staging-")[1]}'
    os.rename(tmp_path / stale[0], other_tool)  # the same folder, but another tool's: not touched
    run_python(f"""
        import os, signal
        from ev_climate_bag.outputs import StagedDir
        staged = StagedDir('out2', {TOOL!r})
        os.kill(os.getpid(), signal.SIGKILL)
    """, tmp_path)
    gone = subprocess.Popen([sys.executable, '-c', 'pass'])
    gone.wait()
    look_alike = tmp_path / f'.out.{TOOL}-staging-{gone.pid}-abc'  # named like one, without its marker
    look_alike.mkdir()
    (look_alike / 'keep.txt').write_text('mine')
    publish(tmp_path / 'out', {'a.csv': '1'})
    assert leftovers(tmp_path) == sorted([other_tool.name, look_alike.name])
    assert (look_alike / 'keep.txt').read_text() == 'mine'


def test_a_swap_killed_between_its_renames_is_completed_by_the_next_run(tmp_path: Path) -> None:
    publish(tmp_path / 'out', {'a.csv': 'old'})
    killed = run_python(f"""
        import os, pathlib, signal
        from ev_climate_bag.outputs import StagedDir
        staged = StagedDir('out', {TOOL!r})
        staged.path.mkdir()
        (staged.path / 'a.csv').write_text('new')
        rename, calls = pathlib.Path.rename, []
        def killing_rename(self, target):
            calls.append(target)
            if len(calls) == 2:  # the old result is aside, the new one not yet in
                os.kill(os.getpid(), signal.SIGKILL)
            return rename(self, target)
        pathlib.Path.rename = killing_rename
        staged.commit()
    """, tmp_path)
    assert killed.returncode == -signal.SIGKILL, killed.stderr
    assert not (tmp_path / 'out').exists()
    assert clean_stale(tmp_path, TOOL)
    assert (tmp_path / 'out' / 'a.csv').read_text() == 'new' and leftovers(tmp_path) == []


def test_a_signal_during_the_swap_is_taken_after_it(tmp_path: Path) -> None:
    publish(tmp_path / 'out', {'a.csv': 'old'})
    result = run_python(f"""
        import os, pathlib, signal
        from ev_climate_bag.outputs import StagedDir
        # Ctrl-C raises KeyboardInterrupt, as in a terminal, whatever this test run inherited (a
        # background job of a non-interactive shell starts with SIGINT ignored, and a process
        # that ignores SIGINT rightly keeps ignoring it after the swap).
        signal.signal(signal.SIGINT, signal.default_int_handler)
        staged = StagedDir('out', {TOOL!r})
        staged.path.mkdir()
        (staged.path / 'a.csv').write_text('new')
        rename = pathlib.Path.rename
        def interrupted_rename(self, target):
            os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C between the two renames
            return rename(self, target)
        pathlib.Path.rename = interrupted_rename
        try:
            staged.commit()
        except KeyboardInterrupt:
            print('interrupted after the swap')
    """, tmp_path)
    assert 'interrupted after the swap' in result.stdout, result.stderr
    assert tree(tmp_path / 'out')['a.csv'] == b'new' and leftovers(tmp_path) == []


def test_output_files_replace_only_an_unchanged_file_of_the_same_tool(tmp_path: Path) -> None:
    mine = tmp_path / 'mine.json'
    mine.write_text('{"user": 1}')
    with pytest.raises(OutputError, match="--json: '.*mine.json' exists and is not an unchanged earlier"):
        write_out_file(mine, '{}', TOOL, '--json')
    assert mine.read_text() == '{"user": 1}'
    out = tmp_path / 'bench.json'
    write_out_file(out, '{"run": 1}', TOOL, '--json')
    write_out_file(out, '{"run": 2}', TOOL, '--json')  # its own, unchanged: replaced
    assert out.read_text() == '{"run": 2}'
    out.write_text('{"run": 2, "edited": true}')
    with pytest.raises(OutputError, match='not an unchanged earlier'):
        check_out_file(out, TOOL, '--json')
    with pytest.raises(OutputError, match='is a directory'):
        check_out_file(tmp_path, TOOL, '--json')
    assert leftovers(tmp_path) == []


def test_named_outputs_replace_only_their_own_files(tmp_path: Path) -> None:
    names = ('report.md', 'figures')
    check_names(tmp_path / 'new', names, (TOOL,))
    (tmp_path / 'report.md').write_text('mine')
    (tmp_path / 'data.csv').write_text('mine')
    with pytest.raises(OutputError, match="holds 'report.md', which test-tool did not write"):
        check_names(tmp_path, names, (TOOL,))
    publish(tmp_path / 'result', {'report.md': 'old'})
    check_names(tmp_path / 'result', names, (TOOL,))


def test_new_subfolders_never_reuse_a_name(tmp_path: Path) -> None:
    (tmp_path / 'plant.log').write_text('old log')
    first = new_subfolder(tmp_path, 'graph', '--log-dir')
    second = new_subfolder(tmp_path, 'graph', '--log-dir')
    assert first != second and first.is_dir() and second.is_dir()
    assert (tmp_path / 'plant.log').read_text() == 'old log'
    with pytest.raises(OutputError, match="--log-dir: '.*plant.log' exists and is not a directory"):
        new_subfolder(tmp_path / 'plant.log', 'graph', '--log-dir')


# ---------------------------------------------------------------------------- the bag tools
def small_bag(path: Path) -> Path:
    """A bag of three cabin states."""
    with BagWriter(path) as writer:
        writer.add_topic('/plant/cabin', 'ev_climate_msgs/msg/CabinState', [])
        for i in range(3):
            writer.write('/plant/cabin', serialize_message(CabinState()), 10**9 * (i + 1), 10**9 * (i + 1))
    return path


def test_bag_to_csv_refuses_a_users_folder_and_replaces_its_own_export(tmp_path: Path) -> None:
    bag = small_bag(tmp_path / 'bag')
    users = tmp_path / 'users'
    users.mkdir()
    (users / 'notes.txt').write_text('mine')
    cli = subprocess.run([sys.executable, '-m', 'ev_climate_bag.bag_csv', str(bag), '--out', str(users)],
                         capture_output=True, text=True, timeout=60)
    assert cli.returncode == 2 and len(cli.stderr.strip().splitlines()) == 1 and 'Traceback' not in cli.stderr
    assert 'is not an earlier bag-to-csv result' in cli.stderr and tree(users) == {'notes.txt': b'mine'}
    export_csv(bag, tmp_path / 'csv')
    (tmp_path / 'csv' / 'plant_cabin.csv').write_text('changed')
    export_csv(bag, tmp_path / 'csv')  # its own export: replaced by a complete new one
    assert (tmp_path / 'csv' / 'plant_cabin.csv').read_text().count('\n') == 4 and leftovers(tmp_path) == []


def test_recover_bag_refuses_a_users_folder_and_leaves_no_staging(tmp_path: Path) -> None:
    bag = small_bag(tmp_path / 'bag')
    users = tmp_path / 'users'
    users.mkdir()
    (users / 'notes.txt').write_text('mine')
    with pytest.raises(OutputError, match="dst: '.*users' is not empty"):
        recover_bag(bag, users)
    assert tree(users) == {'notes.txt': b'mine'}
    recover_bag(bag, tmp_path / 'recovered')
    recover_bag(bag, tmp_path / 'recovered')  # its own earlier result: replaced
    assert (tmp_path / 'recovered' / 'recovered_0.mcap').is_file() and leftovers(tmp_path) == []
