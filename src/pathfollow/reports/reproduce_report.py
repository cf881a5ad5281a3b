"""Write everything ``pathfollow reproduce`` produces: tables, figures, report.md/.html."""

from __future__ import annotations

from pathlib import Path

from pathfollow.experiments.case import run_record
from pathfollow.experiments.compare import write_comparison
from pathfollow.experiments.reproduce import ReproduceResult
from pathfollow.io import write_frame_csv, write_json, write_text
from pathfollow.metrics.registry import view
from pathfollow.reports.figures import comparison_figures, iwpei_bars
from pathfollow.reports.html import Report

FIGS = {
    "eq14/handling": {"trajectory": "Fig. 7", "lateral": "Fig. 8", "steer": "Fig. 9", "yaw": "Fig. 10", "ay": "beyond the paper"},
    "eq14/dlc-120": {"trajectory": "Fig. 11", "lateral": "beyond the paper", "steer": "Fig. 12", "yaw": "Fig. 13", "ay": "Fig. 14"},
    "no-rate-limit/handling": {"trajectory": "Fig. 7", "lateral": "Fig. 8", "steer": "Fig. 9", "yaw": "Fig. 10", "ay": "beyond the paper"},
    "no-rate-limit/dlc-120": {"trajectory": "Fig. 11", "lateral": "beyond the paper", "steer": "Fig. 12", "yaw": "Fig. 13", "ay": "Fig. 14"},
    "handling": {"trajectory": "Fig. 7", "lateral": "Fig. 8", "steer": "Fig. 9", "yaw": "Fig. 10", "ay": "beyond the paper"},
    "dlc-120": {"trajectory": "Fig. 11", "lateral": "beyond the paper", "steer": "Fig. 12", "yaw": "Fig. 13", "ay": "Fig. 14"},
}


def write_comparison_with_figures(out_dir: Path, comp, scenario: str, figure_numbers: dict[str, str] | None = None) -> list[Path]:
    write_comparison(out_dir, comp)
    if not comp.outputs:
        return []
    from pathfollow.experiments.case import build_path_and_cones

    path, _ = build_path_and_cones(comp.outputs[0].case)
    cones = comp.outputs[0].cones
    cones_frame = None
    if cones is not None:
        from pathfollow.scenarios.registry import get_scenario

        o = comp.outputs[0].case
        cones_frame = get_scenario(o.scenario, **dict(o.scenario_params)).cones_frame()
    return comparison_figures(comp.outputs, path, cones_frame, Path(out_dir) / "figures", scenario, figure_numbers or {})


def write_reproduce(out_dir: Path, res: ReproduceResult, sections=()) -> Path:
    """``sections``: callables ``f(report)`` adding sections after the stability maps (the fair table of ``--tuned``)."""
    import pandas as pd

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    figures: dict[str, list[Path]] = {}
    for scen, comp in res.scenarios.items():
        figures[scen] = write_comparison_with_figures(out_dir / scen, comp, scen, FIGS.get(scen))
    robust_figs = {}
    for scen, (comp, per_rows) in res.robustness.items():
        reading, _, name = scen.rpartition("/")
        rdir = out_dir / reading / f"robustness-{name}"
        write_comparison(rdir, comp, label=lambda o: o.case.label.replace("/", "_"))
        write_frame_csv(rdir / "per.csv", pd.DataFrame(per_rows))
        robust_figs[scen] = iwpei_bars(comp.rows, rdir / "figures" / "iwpei_bars.png", f"IWPEI in the robustness test, {scen} (Fig. 15)")
    write_frame_csv(out_dir / "table3.csv", pd.DataFrame(res.table3))
    write_frame_csv(out_dir / "table4.csv", pd.DataFrame(res.table4))
    write_frame_csv(out_dir / "table5.csv", pd.DataFrame(res.table5))
    write_frame_csv(out_dir / "reductions.csv", pd.DataFrame(res.reductions))
    write_frame_csv(out_dir / "computation_time.csv", pd.DataFrame(res.timing))
    first_case = next(iter(res.scenarios.values())).outputs[0].case if next(iter(res.scenarios.values())).outputs else None
    write_json(out_dir / "reproduce.json", {
        "quick": res.quick, "wall_time_s": res.wall_time_s, "table3": res.table3, "table4": res.table4, "table5": res.table5,
        "reductions": res.reductions, "computation_time": res.timing, "open_choices": res.open_choices,
        **(run_record(first_case) if first_case else {}),
    })

    rep = Report("pathfollow: reproduction of 'Robust Backstepping Super-Twisting Sliding Mode Control for Autonomous Vehicle Path Following'")
    rep.para(f"Mode: {'quick (handling course truncated to 30 s, robustness on dlc-120 with 2 masses x 2 tyres)' if res.quick else 'full'}. "
             f"Wall time {res.wall_time_s:.1f} s. Plant: dual-track model with Table II tyres (our stand-in for CarSim); controllers use the nominal Table I parameters.")
    rep.para("Readings: 'eq14' applies the +-20 deg and +-25 deg/s limits as printed; 'no-rate-limit' keeps the angle limit only; "
             "'matched-tyres' is eq14 on plant tyres matched per axle to the design model's mu*Cf, mu*Cr (the Table I/II mismatch taken out). "
             "Under eq. 14's rate limit the paper's SMC and STA gains are unstable (see the notes below and docs/paper-notes.md).")
    rep.heading("Table III: normal driving (handling course)")
    cols = ["reading", "controller", "status", "iwpei_pct", "iwpei_pct_paper", "compute_time_total_ms", "compute_time_median_us", "compute_time_paper_ms",
            *view("report")]
    rep.table(res.table3, cols)
    rep.heading("Table IV: fierce driving (double lane change at 120 km/h)")
    rep.table(res.table4, cols + ["cone_hits"])
    rep.heading("Table V: fluctuation of IWPEI (Per) over six plants")
    rep.table(res.table5, ["reading", "scenario", "controller", "per_pct", "per_pct_paper", "iwpei_min", "iwpei_max", "n_completed", "n_variants"])
    rep.heading("The abstract's reductions (STA against each benchmark)")
    rep.para("The paper's figures are percentage-point differences (e.g. 87.1 - 46.6 = 40.5); ours are given as points and as relative reductions.")
    rep.table(res.reductions, ["reading", "comparison", "subject", "sta_vs", "paper_points", "ours_points", "ours_relative_pct"])
    rep.heading("Computation time")
    rep.para("Per-step controller compute time on this machine (the paper's 'computation time' is not defined; its values are listed beside ours).")
    rep.table(res.timing, ["reading", "scenario", "controller", "median_us", "p99_us", "max_us", "total_ms", "ratio_to_sta", "paper_ms"])
    for scen, files in figures.items():
        rep.heading(f"Figures: {scen}")
        for f in files:
            rep.figure(f, f"{scen}: {f.stem.replace('_', ' ')}", out_dir)
    for scen, f in robust_figs.items():
        rep.heading(f"Figure 15: robustness on {scen}")
        rep.figure(f, f"IWPEI per controller and plant ({scen})", out_dir)
    if res.stability is not None:
        _stability_section(rep, out_dir, res.stability)
    for section in sections:
        section(rep)
    rep.heading("What the paper left open that shaped these numbers")
    rep.bullets(res.open_choices)
    write_text(out_dir / "report.md", rep.markdown())
    write_text(out_dir / "report.html", rep.html())
    return out_dir / "report.html"


def _stability_section(rep: Report, out_dir: Path, stab) -> None:
    """Stability maps (issue 10): the green shares and one heat map per controller and grid."""
    from pathfollow.reports.stability_figures import write_stability_figures

    figures = write_stability_figures(out_dir / "stability", stab)
    g = stab.grid
    rep.heading(f"Stability maps ({stab.plant}, reading {stab.reading})")
    rep.para(f"Green: the run completed and |e| <= {100 * g.band_m:g} cm from some t <= {g.green_within_s:g} s to the end ({g.duration_s:g} s). "
             f"Target: |offset| <= 1 m or |heading| <= 5 deg at 30-120 km/h. Circle R = {g.radius_m:g} m up to {stab.circle_speed_limit_kmh:.0f} km/h "
             f"({g.friction_margin:g}*mu*g). Cells: stability/stability.csv.")
    rep.table([r for r in stab.summary if r["road"] == "both"] + [r for r in stab.summary if r["road"] != "both"],
              ["controller", "grid", "road", "n_cells", "n_green", "green_share", "green_share_target"])
    for f in figures:
        rep.figure(f, f.stem.replace("_", " "), out_dir)
