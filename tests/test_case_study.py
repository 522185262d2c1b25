"""The case study end to end over real processes: run, record, analyse, re-analyse, reject bad input."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader

from ev_climate_msgs.msg import CabinState

from scenarios import write_scenario

CONTROLLERS = ("hierarchical", "single_layer", "rule_based")
DURATION_S, DOOR_AT_S, DOOR_S = 100.0, 30.0, 20.0
STEPS = int(DURATION_S) + 1  # states 0..DURATION_S, one per 1 s step


def _run(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=timeout, env=env)


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    """One multi-process case study on a short door scenario, shared by the tests below."""
    root = tmp_path_factory.mktemp("case_study")
    scenario = write_scenario(root / "short.yaml", duration_s=DURATION_S, door_at_s=DOOR_AT_S, door_duration_s=DOOR_S)
    out = root / "out"
    result = _run("-m", "ev_climate_tools.case_study", "--scenario", str(scenario), "--out", str(out))
    assert result.returncode == 0, result.stderr[-3000:]
    return out


def _mcap_messages(bag_dir: Path) -> dict[str, list[bytes]]:
    with open(bag_dir / f"{bag_dir.name}_0.mcap", "rb") as f:
        reader = make_reader(f)
        messages: dict[str, list[bytes]] = {}
        for _, channel, message in reader.iter_messages():
            messages.setdefault(channel.topic, []).append(message.data)
    return messages


def test_results_layout(study: Path) -> None:
    for controller in CONTROLLERS:
        assert (study / controller / f"{controller}_0.mcap").is_file()
        assert (study / controller / "metadata.yaml").is_file()
    assert (study / "metrics.json").is_file() and (study / "report.md").is_file()
    assert len(list((study / "figures").glob("*.png"))) >= 5
    metrics = json.loads((study / "metrics.json").read_text())
    assert set(metrics["controllers"]) == set(CONTROLLERS)
    assert metrics["paper_pct"]["section4_drop"] == {"vs_single_layer": 46.96, "vs_rule_based": 51.33}
    assert set(metrics["reductions_pct"]) == {"section4_drop", "max_section_gap", "mean_cabin_overshoot"}
    assert not list(study.parent.glob(".out.partial-*"))


def test_bags_hold_every_step_in_both_readers(study: Path) -> None:
    for controller in CONTROLLERS:
        bag = study / controller
        by_mcap = _mcap_messages(bag)
        for topic in ("/plant/cabin", "/plant/coolant", "/plant/battery", "/plant/vehicle",
                      "/control/coolant_flows", "/control/section_airflows"):
            assert len(by_mcap[topic]) == STEPS, (controller, topic)
        assert len(by_mcap["/plant/door"]) == 2
        with AnyReader([bag]) as reader:
            counts: dict[str, int] = {}
            for connection, _, raw in reader.messages():
                reader.deserialize(raw, connection.msgtype)
                counts[connection.topic] = counts.get(connection.topic, 0) + 1
        assert counts == {topic: len(msgs) for topic, msgs in by_mcap.items()}


def test_hierarchical_and_single_layer_coincide_until_the_door_opens(study: Path) -> None:
    temps = {}
    for controller in ("hierarchical", "single_layer"):
        cabin = [deserialize_message(raw, CabinState) for raw in _mcap_messages(study / controller)["/plant/cabin"]]
        temps[controller] = np.array([c.section_temperature_c for c in sorted(cabin, key=lambda c: c.header.stamp.sec)])
    before = int(DOOR_AT_S)
    assert np.array_equal(temps["hierarchical"][:before + 1], temps["single_layer"][:before + 1])
    assert not np.allclose(temps["hierarchical"][before + 3:], temps["single_layer"][before + 3:])


def test_report_rebuilds_identical_metrics_from_the_bags(study: Path, tmp_path: Path) -> None:
    copy = tmp_path / "copy"
    shutil.copytree(study, copy)
    (copy / "metrics.json").unlink()
    result = _run("-m", "ev_climate_tools.report", *(str(copy / c) for c in CONTROLLERS), "--out", str(copy))
    assert result.returncode == 0, result.stderr
    assert (copy / "metrics.json").read_text() == (study / "metrics.json").read_text()


@pytest.mark.parametrize("args, names", [
    (["--controllers", "hierarchical,bogus"], "--controllers"),
    (["--scenario", "/nonexistent/scenario.yaml"], "scenario.yaml"),
    (["--timeout", "-1"], "--timeout"),
])
def test_bad_options_give_one_line_and_exit_2(tmp_path: Path, args: list[str], names: str) -> None:
    out = tmp_path / "out"
    result = _run("-m", "ev_climate_tools.case_study", "--out", str(out), *args, timeout=60)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and names in lines[0] and "Traceback" not in result.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_invalid_scenario_file_names_the_field(tmp_path: Path) -> None:
    bad = write_scenario(tmp_path / "bad.yaml", duration_s=60.0, door_at_s=None, ambient_temperature_c=float("nan"))
    out = tmp_path / "out"
    result = _run("-m", "ev_climate_tools.case_study", "--scenario", str(bad), "--out", str(out), timeout=60)
    assert result.returncode == 2 and "ambient_temperature_c" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not out.exists()
