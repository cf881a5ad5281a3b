"""Heat maps of the stability maps: one PNG per controller and grid, straight and circle side by side.

Each cell is coloured by its verdict -- green (passed: completed, no sustained
steer limit cycle, settled within the band within ``green_within_s``), amber
(completed but failed: settled later or not at all, or in a limit cycle), red
(did not complete: off-path, spun, diverged, error) -- and labelled with its
settling time in s, "osc" (a steer limit cycle), "chat" (settled, but the steer chatters),
"n.s." (not settled) or the status. Circle speeds
beyond the friction limit are left blank.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402

from pathfollow.reports.figures import _save  # noqa: E402

VERDICT_COLORS = ("#2ca02c", "#f2b01e", "#d62728")  # green, amber, red
STATUS_SHORT = {"off-path": "off", "spun": "spun", "diverged": "div", "timeout": "t/o", "error": "err"}
AXES = {"offset": ("initial_offset_m", "initial lateral offset (m)"), "heading": ("initial_heading_deg", "initial heading error (deg)")}


def _verdict(row: dict[str, Any]) -> int:
    if row["green"]:
        return 0
    return 1 if row["status"] == "completed" else 2


def _label(row: dict[str, Any]) -> str:
    if row["status"] != "completed":
        return STATUS_SHORT.get(row["status"], str(row["status"]))
    if row.get("verdict_reason") in ("oscillation", "chatter"):
        return "osc" if row["verdict_reason"] == "oscillation" else "chat"
    return "n.s." if row["settle_time_s"] is None else f"{row['settle_time_s']:.1f}"


def _panel(ax, rows: Sequence[dict[str, Any]], column: str, speeds: Sequence[float], values: Sequence[float], title: str) -> None:
    grid = np.full((len(values), len(speeds)), np.nan)
    by_cell = {(r["speed_kmh"], r[column]): r for r in rows}
    for i, v in enumerate(values):
        for j, s in enumerate(speeds):
            r = by_cell.get((s, v))
            if r is None:
                continue
            grid[i, j] = _verdict(r)
            ax.text(j, i, _label(r), ha="center", va="center", fontsize=7, color="white" if _verdict(r) == 2 else "black")
    ax.imshow(grid, origin="lower", aspect="auto", cmap=ListedColormap(VERDICT_COLORS), vmin=-0.5, vmax=2.5, interpolation="nearest")
    ax.set_xticks(range(len(speeds)), [f"{s:g}" for s in speeds])
    ax.set_yticks(range(len(values)), [f"{v:g}" for v in values])
    ax.set_xlabel("speed (km/h)")
    ax.set_title(title, fontsize=9)


def stability_map(rows: Sequence[dict[str, Any]], grid_name: str, out: Path, *, title: str, road_titles: dict[str, str]) -> Path:
    column, ylabel = AXES[grid_name]
    speeds = sorted({r["speed_kmh"] for r in rows})
    values = sorted({r[column] for r in rows})
    roads = [road for road in ("straight", "circle") if road in road_titles]
    fig, axes = plt.subplots(1, len(roads), figsize=(max(7.0, 1.0 + 0.55 * len(speeds) * len(roads)), 1.8 + 0.35 * len(values)), squeeze=False, sharey=True)
    for ax, road in zip(axes[0], roads):
        _panel(ax, [r for r in rows if r["road"] == road], column, speeds, values, road_titles[road])
    axes[0][0].set_ylabel(ylabel)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, out)


def write_stability_figures(out_dir: Path, res) -> list[Path]:
    """``out_dir/figures/stability_<controller>_<grid>.png`` for a :class:`StabilityResult`."""
    out_dir = Path(out_dir)
    g = res.grid
    dropped = f"\n(blank: V^2/R > {g.friction_margin:g} mu g above {res.circle_speed_limit_kmh:.0f} km/h)" if res.dropped_circle_speeds_kmh else ""
    road_titles = {"straight": "straight", "circle": f"circle R = {g.radius_m:g} m{dropped}"}
    paths = []
    for controller in dict.fromkeys(r["controller"] for r in res.table):
        for grid_name in ("offset", "heading"):
            rows = [r for r in res.table if r["controller"] == controller and r["grid"] == grid_name]
            if not rows:
                continue
            title = (f"{controller}, {res.plant}, reading {res.reading}\ngreen: |e| <= {100 * g.band_m:g} cm from t <= {g.green_within_s:g} s "
                     f"to {g.duration_s:g} s; cell: settling time (s) or status")
            paths.append(stability_map(rows, grid_name, out_dir / "figures" / f"stability_{controller}_{grid_name}.png", title=title, road_titles=road_titles))
    return paths
