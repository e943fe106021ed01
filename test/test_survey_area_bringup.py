"""bringup flies a rotated, irregular survey area in closed loop (docs/survey-areas.md): every
detection the simulated vehicle makes lies on a survey cell, so belief_server drops none."""

import re
import subprocess

import yaml

from test.optional import need

need("rclpy")

from test.processes import BIN  # noqa: E402
from test.test_survey_area_scenario import worked_example  # noqa: E402


def test_bringup_flies_a_rotated_irregular_area(tmp_path):
    doc = worked_example()
    doc["missions"]["characterization"]["budget"] = 9
    path = tmp_path / "area.yaml"
    path.write_text(yaml.safe_dump(doc))
    figure = tmp_path / "mission.png"
    run = subprocess.run([str(BIN / "bringup"), "--ros-args", "-p", f"scenario:={path}", "-p", "speed:=20.0",
                          "-p", f"figure:={figure}"], capture_output=True, text=True, timeout=180)
    log = run.stdout + run.stderr
    assert run.returncode == 0, log
    found = re.search(r"detections applied (\d+), dropped (\d+)", log)
    assert found is not None, log
    applied, dropped = (int(v) for v in found.groups())
    assert applied > 0 and dropped == 0, log
    assert figure.is_file()
