"""``--geojson`` / ``--geotiff`` of ``plan`` and ``replay``: geographic files, refused clearly (exit 2)
for a scenario without a CRS or a path that cannot be written."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from search_planner.cli.common import UsageError
from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.scenario import Scenario
from search_planner.planning.planner import PlanResult


def write_geojson(path: str, scenario: Scenario, result: PlanResult, env_belief: np.ndarray,
                  evidence: CellEvidence | None = None) -> None:
    from search_planner.io.geojson import GeoError, write_plan_geojson

    try:
        write_plan_geojson(path, scenario, result, env_belief, evidence=evidence)
    except GeoError as exc:
        raise UsageError(f"--geojson {path}: {exc}") from None
    except OSError as exc:
        raise UsageError(f"--geojson {path}: cannot write ({exc.strerror or exc})") from None


def write_geotiffs(folder: str, scenario: Scenario, environment: np.ndarray, objects: np.ndarray) -> list[Path]:
    from rasterio.errors import RasterioIOError

    from search_planner.io.geojson import GeoError
    from search_planner.io.geotiff import write_belief_geotiffs

    try:
        return write_belief_geotiffs(folder, scenario, environment, objects)
    except GeoError as exc:
        raise UsageError(f"--geotiff {folder}: {exc}") from None
    except (OSError, RasterioIOError) as exc:
        raise UsageError(f"--geotiff {folder}: cannot write ({exc})") from None
