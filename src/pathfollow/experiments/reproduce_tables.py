"""The result tables of a reproduce run, shared by the run's result (experiments/reproduce.py) and
the report layer's view of them read back from files (reports/report_body.py). No imports
beyond the standard library: the docs command reads them without loading the experiments."""

from __future__ import annotations

import dataclasses
from typing import Any


@dataclasses.dataclass
class ReproduceTableSet:
    """The result tables of a reproduce run and how it ran: what the run returns and what the
    report layer's ``ReproduceTables`` (the same, read back from files) holds."""

    table3: list[dict[str, Any]]
    table4: list[dict[str, Any]]
    table5: list[dict[str, Any]]
    reductions: list[dict[str, Any]]
    timing: list[dict[str, Any]]
    quick: bool
    wall_time_s: float
