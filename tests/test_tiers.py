"""The test tiers of conftest.py: every test is pure or integration; a test of tests/ is
integration unless marked pure, and a pure mark on a test that uses a ROS context is refused."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SMOKE = "tests/test_interfaces_smoke.py"


def _collected(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:randomly", *args],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)


def _names(result: subprocess.CompletedProcess) -> set[str]:
    return {line.split("::")[1].split("[")[0] for line in result.stdout.splitlines() if "::" in line}


@pytest.mark.pure
@pytest.mark.slow  # collects in a pytest process of its own
def test_a_test_of_tests_is_integration_unless_marked_pure() -> None:
    pure, integration = _collected(SMOKE, "-m", "pure"), _collected(SMOKE, "-m", "integration")
    assert _names(pure) == {"test_every_step_message_carries_a_header", "test_every_message_field_states_its_unit"}
    assert _names(integration) == {"test_every_message_type_round_trips_between_two_nodes"}
    assert _names(_collected(SMOKE, "-m", "pure and integration")) == set()


@pytest.mark.pure
@pytest.mark.slow  # collects in a pytest process of its own
def test_a_pure_mark_on_a_test_with_a_ros_context_is_refused(tmp_path: Path) -> None:
    module = tmp_path / "test_refused.py"
    module.write_text("import pytest\n\n\n@pytest.mark.pure\ndef test_x(ros_context):\n    pass\n")
    result = _collected("-p", "conftest", "--rootdir", str(tmp_path), str(module))  # the tiers of this repository
    assert result.returncode != 0
    assert "test_x is marked pure but uses a ROS context" in result.stdout + result.stderr
