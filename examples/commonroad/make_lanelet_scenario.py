"""Write the small CommonRoad scenario the lanelet-path tests read (tests/data/commonroad_lanelets.xml).

Four lanelets, 3.5 m wide, written with commonroad-io's CommonRoadFileWriter (XML):

- 100: straight, 60 m east from (0, 0), speed-limit sign 70 km/h;
- 101: left arc, radius 80 m, 45 deg (successor of 100), speed-limit sign 50 km/h;
- 102: straight, 50 m on at 45 deg (successor of 101), no sign (the 50 km/h limit holds on);
- 103: a straight lane beside 100 (adjacent, not connected, no sign).

Limits are TrafficSignIDGermany.MAX_SPEED signs (value in m/s, as CommonRoad stores them).
Centre vertices are 2 m apart. Run from the repository root:

    python examples/commonroad/make_lanelet_scenario.py [OUT.xml]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from commonroad.common.file_writer import CommonRoadFileWriter, OverwriteExistingFile
from commonroad.common.util import FileFormat
from commonroad.planning.planning_problem import PlanningProblemSet
from commonroad.scenario.lanelet import Lanelet, LaneletType
from commonroad.scenario.scenario import Scenario, ScenarioID
from commonroad.scenario.traffic_sign import TrafficSign, TrafficSignElement, TrafficSignIDGermany

WIDTH = 3.5  # m
SPACING = 2.0  # m between centre vertices
RADIUS = 80.0  # m
ARC = math.radians(45.0)
LIMITS_KMH = {100: 70.0, 101: 50.0}
DEFAULT_OUT = Path(__file__).resolve().parents[2] / "tests" / "data" / "commonroad_lanelets.xml"


def straight(x0: float, y0: float, heading: float, length: float) -> np.ndarray:
    s = np.linspace(0.0, length, int(round(length / SPACING)) + 1)
    return np.column_stack([x0 + s * math.cos(heading), y0 + s * math.sin(heading)])


def left_arc(x0: float, y0: float, heading: float, radius: float, angle: float) -> np.ndarray:
    n = int(round(radius * angle / SPACING)) + 1
    phi = np.linspace(0.0, angle, n)
    cx, cy = x0 - radius * math.sin(heading), y0 + radius * math.cos(heading)
    return np.column_stack([cx + radius * np.sin(heading + phi), cy - radius * np.cos(heading + phi)])


def bounds(centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = np.gradient(centre, axis=0)
    normal = np.column_stack([-d[:, 1], d[:, 0]]) / np.hypot(d[:, 0], d[:, 1])[:, None]
    return centre + 0.5 * WIDTH * normal, centre - 0.5 * WIDTH * normal


def lanelet(lanelet_id: int, centre: np.ndarray, **links) -> Lanelet:
    left, right = bounds(centre)
    return Lanelet(left, centre, right, lanelet_id, lanelet_type={LaneletType.URBAN}, **links)


def build() -> Scenario:
    c100 = straight(0.0, 0.0, 0.0, 60.0)
    c101 = left_arc(*c100[-1], 0.0, RADIUS, ARC)
    c102 = straight(*c101[-1], ARC, 50.0)
    c103 = straight(0.0, WIDTH, 0.0, 60.0)
    scenario = Scenario(0.1, ScenarioID(country_id="DEU", map_name="pathfollow", map_id=1))
    network = scenario.lanelet_network
    network.add_lanelet(lanelet(100, c100, successor=[101], adjacent_left=103, adjacent_left_same_direction=True))
    network.add_lanelet(lanelet(101, c101, predecessor=[100], successor=[102]))
    network.add_lanelet(lanelet(102, c102, predecessor=[101]))
    network.add_lanelet(lanelet(103, c103, adjacent_right=100, adjacent_right_same_direction=True))
    for sign_id, (lanelet_id, kmh) in enumerate(LIMITS_KMH.items(), start=200):
        element = TrafficSignElement(TrafficSignIDGermany.MAX_SPEED, [f"{kmh / 3.6:.4f}"])
        sign = TrafficSign(sign_id, [element], {lanelet_id}, network.find_lanelet_by_id(lanelet_id).center_vertices[0])
        network.add_traffic_sign(sign, {lanelet_id})
    return scenario


def main(out: Path) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    writer = CommonRoadFileWriter(build(), PlanningProblemSet(), author="pathfollow", affiliation="pathfollow", source="examples/commonroad/make_lanelet_scenario.py",
                                  tags=set(), file_format=FileFormat.XML)
    writer.write_to_file(str(out), OverwriteExistingFile.ALWAYS)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_OUT)
