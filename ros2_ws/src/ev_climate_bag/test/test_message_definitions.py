"""Definition text in rosbag2's LocalMessageDefinitionSource format, and type hashes."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest
from rosbags.typesys import get_types_from_msg

from ev_climate_bag import message_definitions as md

SEP = '\n' + '=' * 80 + '\nMSG: '
SHARE = Path(sys.prefix) / 'share'
PROJECT_MSGS = Path(__file__).resolve().parents[2] / 'ev_climate_msgs' / 'msg'


def msg_text(package: str, name: str) -> str:
    return (SHARE / package / 'msg' / f'{name}.msg').read_text()


@pytest.fixture(autouse=True)
def _fresh_caches():
    for func in (md._load, md.full_definition, md.type_hash):
        func.cache_clear()
    yield
    for func in (md._load, md.full_definition, md.type_hash):
        func.cache_clear()


def test_temperature_definition_matches_rosbag2_layout():
    expected = (msg_text('sensor_msgs', 'Temperature')
                + SEP + 'std_msgs/Header\n' + msg_text('std_msgs', 'Header')
                + SEP + 'builtin_interfaces/Time\n' + msg_text('builtin_interfaces', 'Time'))
    definition = md.full_definition('sensor_msgs/msg/Temperature')
    assert definition.encoding == 'ros2msg'
    assert definition.text == expected
    assert definition.text.startswith('# Single temperature reading.\n')


def test_diagnostic_array_nested_depth_first_sorted_each_once():
    expected = (msg_text('diagnostic_msgs', 'DiagnosticArray')
                + SEP + 'diagnostic_msgs/DiagnosticStatus\n'
                + msg_text('diagnostic_msgs', 'DiagnosticStatus')
                + SEP + 'diagnostic_msgs/KeyValue\n' + msg_text('diagnostic_msgs', 'KeyValue')
                + SEP + 'std_msgs/Header\n' + msg_text('std_msgs', 'Header')
                + SEP + 'builtin_interfaces/Time\n' + msg_text('builtin_interfaces', 'Time'))
    assert md.full_definition('diagnostic_msgs/msg/DiagnosticArray').text == expected


@pytest.mark.parametrize('type_name', [
    'sensor_msgs/msg/Temperature', 'diagnostic_msgs/msg/DiagnosticArray',
    'sensor_msgs/msg/Imu', 'std_msgs/msg/String', 'rosgraph_msgs/msg/Clock',
])
def test_definition_parses_with_independent_rosbags_parser(type_name):
    types = get_types_from_msg(md.full_definition(type_name).text, type_name)
    assert type_name in types


@pytest.mark.parametrize(('line', 'expected'), [
    ('float64[4] x  # four values', 'float64'),
    ('uint8[] data', 'uint8'),
    ('Foo[<=3] foos', 'Foo'),
    ('string<=8 s', 'string'),
    ('string<=5[<=2] names', 'string'),
    ('byte OK=0', 'byte'),
    ('int32 a 5', 'int32'),
    ('  builtin_interfaces/Time stamp', 'builtin_interfaces/Time'),
    ('# std_msgs/Header in a comment', None),
    ('', None),
])
def test_field_type_of_line(line, expected):
    assert md.field_type_of_line(line) == expected


def test_type_hash_from_installed_json():
    assert md.type_hash('sensor_msgs/msg/Temperature') == (
        'RIHS01_72514a14126ab9f8a9abec974c78e5610a367b59db5da355ff1fb982d5bad4b8')
    assert md.type_hash('nonexistent_pkg_xyz/msg/Foo') == ''


def test_unknown_type_and_bad_name():
    with pytest.raises(md.DefinitionNotFoundError, match="nonexistent_pkg_xyz"):
        md.full_definition('nonexistent_pkg_xyz/msg/Foo')
    with pytest.raises(ValueError, match='not of the form pkg/msg/Type'):
        md.full_definition('not a type')


def make_prefix(root: Path, package: str, files: dict[str, str]) -> Path:
    """An ament prefix with ``package``'s .msg files (and its index marker)."""
    (root / 'share' / 'ament_index' / 'resource_index' / 'packages').mkdir(parents=True,
                                                                          exist_ok=True)
    (root / 'share' / 'ament_index' / 'resource_index' / 'packages' / package).write_text('')
    msg_dir = root / 'share' / package / 'msg'
    msg_dir.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (msg_dir / f'{name}.msg').write_text(text)
    return root


def test_bare_names_arrays_bounds_constants_defaults(tmp_path, monkeypatch):
    outer = ('# outer\nstd_msgs/Header header\nfloat64[4] x\nuint8[4] y\nstring s\nbool b\n'
             'uint64 n\nInner[<=2] inners\nInner[] more\nint32 LIMIT=5\nstring<=8 tag "ab"\n'
             'float32 gain 1.5\n')
    inner = 'builtin_interfaces/Duration d\nint8[] v\n'
    prefix = make_prefix(tmp_path, 'evt_test_msgs', {'Outer': outer, 'Inner': inner})
    monkeypatch.setenv('AMENT_PREFIX_PATH', f'{prefix}:{sys.prefix}')
    text = md.full_definition('evt_test_msgs/msg/Outer').text
    assert text == (outer + SEP + 'evt_test_msgs/Inner\n' + inner
                    + SEP + 'builtin_interfaces/Duration\n'
                    + msg_text('builtin_interfaces', 'Duration')
                    + SEP + 'std_msgs/Header\n' + msg_text('std_msgs', 'Header')
                    + SEP + 'builtin_interfaces/Time\n' + msg_text('builtin_interfaces', 'Time'))


def test_bare_header_inside_std_msgs_resolves_to_std_msgs(tmp_path, monkeypatch):
    prefix = make_prefix(tmp_path, 'std_msgs', {
        'Header': msg_text('std_msgs', 'Header'), 'Stamped': 'Header header\nint32 data\n'})
    shutil.copytree(SHARE / 'builtin_interfaces', tmp_path / 'share' / 'builtin_interfaces')
    (tmp_path / 'share/ament_index/resource_index/packages/builtin_interfaces').write_text('')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(prefix))
    text = md.full_definition('std_msgs/msg/Stamped').text
    assert SEP + 'std_msgs/Header\n' in text
    assert text.count('MSG: ') == 2


def test_project_message_sources_resolve(tmp_path, monkeypatch):
    """The project's .msg sources (ev_climate_msgs) resolve, built or not."""
    if not PROJECT_MSGS.is_dir():
        pytest.skip('ev_climate_msgs sources not present')
    files = {p.stem: p.read_text() for p in PROJECT_MSGS.glob('*.msg')}
    prefix = make_prefix(tmp_path, 'ev_climate_msgs', files)
    monkeypatch.setenv('AMENT_PREFIX_PATH', f'{prefix}:{sys.prefix}')
    for name, source in files.items():
        type_name = f'ev_climate_msgs/msg/{name}'
        text = md.full_definition(type_name).text
        assert text.startswith(source)
        assert get_types_from_msg(text, type_name)


def test_built_project_messages_if_available():
    pytest.importorskip('ev_climate_msgs')
    from ev_climate_msgs import msg as project_msgs
    names = [n for n in dir(project_msgs) if n[:1].isupper()]
    assert names
    for name in names:
        text = md.full_definition(f'ev_climate_msgs/msg/{name}').text
        assert get_types_from_msg(text, f'ev_climate_msgs/msg/{name}')
