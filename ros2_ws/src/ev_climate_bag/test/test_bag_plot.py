"""scripts/plot on a bag written like the recorder writes one: series, units, panels, refusals."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message

from ev_climate_bag.bag_plot import main, read_panels
from ev_climate_bag.qos import profile_to_dict
from ev_climate_bag.records import BagError
from ev_climate_bag.writer import BagWriter
from ev_climate_msgs.msg import CabinState, ControllerStatus, VehicleState

N = 6
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def make_bag(bag: Path) -> None:
    """N steps of cabin and vehicle state, stamped 10 s apart from t = 100 s, logged 1 s later."""
    qos = [profile_to_dict(QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))]
    with BagWriter(bag) as writer:
        writer.add_topic('/plant/cabin', 'ev_climate_msgs/msg/CabinState', qos)
        writer.add_topic('/plant/vehicle', 'ev_climate_msgs/msg/VehicleState', qos)
        writer.add_topic('/control/status', 'ev_climate_msgs/msg/ControllerStatus', qos)
        for i in range(N):
            t = 100 + 10 * i
            cabin = CabinState(section_temperature_c=[20.0 + i, 21.0, 22.0 - i, 23.5],
                               mean_air_temperature_c=21.0 + 0.5 * i, door_open=[False, False, False, i == 2])
            vehicle = VehicleState(speed_m_s=2.0 * i, distance_m=10.0 * i * i)
            status = ControllerStatus(layer='upper', solve_time_s=0.001 * i)
            for msg in (cabin, vehicle, status):
                msg.header.stamp.sec = t
            log = (t + 1) * 10**9
            writer.write('/plant/cabin', serialize_message(cabin), log, log)
            writer.write('/plant/vehicle', serialize_message(vehicle), log, log)
            writer.write('/control/status', serialize_message(status), log, log)


@pytest.fixture
def bag(tmp_path: Path) -> Path:
    make_bag(tmp_path / 'bag')
    return tmp_path / 'bag'


def test_panels_hold_the_recorded_values_on_simulated_time_with_their_units(bag: Path) -> None:
    arrays, one, element, flag = read_panels(bag, ['/plant/cabin.section_temperature_c',
                                                   '/plant/cabin.mean_air_temperature_c',
                                                   '/plant/cabin.section_temperature_c[2]', '/plant/cabin.door_open[3]'])
    t = 100.0 + 10.0 * np.arange(N)  # the stamps, not the log times
    assert list(arrays.lines) == ['[1]', '[2]', '[3]', '[4]'] and arrays.unit == 'degC'
    np.testing.assert_array_equal(arrays.lines['[1]'][0], t)
    np.testing.assert_array_equal(arrays.lines['[1]'][1], 20.0 + np.arange(N))
    np.testing.assert_array_equal(arrays.lines['[3]'][1], 22.0 - np.arange(N))
    assert arrays.time_label.startswith('header.stamp')
    np.testing.assert_array_equal(one.lines['mean_air_temperature_c'][1], 21.0 + 0.5 * np.arange(N))
    assert one.unit == 'degC'
    assert list(element.lines) == ['section_temperature_c[2]']
    np.testing.assert_array_equal(element.lines['section_temperature_c[2]'][1], 22.0 - np.arange(N))
    assert flag.unit == '-' and list(flag.lines['door_open[3]'][1]) == [0, 0, 1, 0, 0, 0]


def test_a_whole_topic_gives_one_panel_per_numeric_field(bag: Path) -> None:
    panels = read_panels(bag, ['/plant/vehicle'])
    names = [p.spec for p in panels]
    assert names == [f'/plant/vehicle.{f}' for f in ('speed_m_s', 'traction_power_w', 'hvac_power_w', 'distance_m',
                                                     'traction_energy_j', 'hvac_energy_j')]
    assert [p.unit for p in panels] == ['m/s', 'W', 'W', 'm', 'J', 'J']
    status = read_panels(bag, ['/control/status'])
    assert '/control/status.layer' not in [p.spec for p in status]  # strings are not plotted
    assert '/control/status.solve_time_s' in [p.spec for p in status]


@pytest.mark.slow  # runs the command as a process
def test_the_cli_writes_a_png_and_replaces_only_its_own(bag: Path, tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / 'cabin.png'
    assert main([str(bag), '/plant/cabin.section_temperature_c', '/plant/vehicle.speed_m_s', '--out', str(out),
                 '--no-window']) == 0
    assert out.read_bytes().startswith(PNG_MAGIC)
    assert capsys.readouterr().out == f'wrote {out} (2 panels)\n'
    assert main([str(bag), '/plant/vehicle.speed_m_s', '--out', str(out), '--no-window']) == 0  # its own file
    mine = tmp_path / 'mine.png'
    mine.write_bytes(b'not from plot')
    assert main([str(bag), '/plant/vehicle.speed_m_s', '--out', str(mine), '--no-window']) == 2
    assert mine.read_bytes() == b'not from plot'
    assert 'is not an unchanged earlier plot output' in capsys.readouterr().err


@pytest.mark.parametrize(('spec', 'message'), [
    ('/plant/cabn', "topic '/plant/cabn' is not in the bag (expected one of /plant/cabin"),
    ('/plant/cabin.section_temperatur', "'section_temperatur' is not a field of ev_climate_msgs/msg/CabinState "
                                        "(expected one of"),
    ('/control/status.layer', "'layer' is not a numeric field of ev_climate_msgs/msg/ControllerStatus"),
])
@pytest.mark.slow  # runs the command as a process
def test_bad_fields_are_one_line_and_exit_2(bag: Path, tmp_path: Path, spec: str, message: str) -> None:
    out = tmp_path / 'x.png'
    result = subprocess.run([sys.executable, '-m', 'ev_climate_bag.bag_plot', str(bag), spec, '--out', str(out)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'plot: error: {spec}: ') and message in lines[0]
    assert not out.exists()


def test_a_corrupt_bag_exits_1_and_writes_nothing(bag: Path, tmp_path: Path) -> None:
    mcap = bag / 'bag_0.mcap'
    data = bytearray(mcap.read_bytes())
    data[len(data) // 3] ^= 0xFF
    mcap.write_bytes(bytes(data))
    out = tmp_path / 'x.png'
    with pytest.raises(BagError):
        read_panels(bag, ['/plant/cabin'])
    assert main([str(bag), '/plant/cabin.mean_air_temperature_c', '--out', str(out), '--no-window']) == 1
    assert not out.exists()
