"""CLI commands for one run's figures: ``plot`` and ``animate`` (argument parsing only)."""

from __future__ import annotations

import argparse
from pathlib import Path

from pathfollow.numeric_text import integer, number
from pathfollow.outputs import IMAGE_SUFFIXES  # matplotlib's formats by suffix (not imported to check an option)


def cmd_plot(args: argparse.Namespace) -> int:
    from pathfollow.reports.run_plot import load_run, save_run_plot

    run = load_run(args.run_dir)  # a bad directory fails here, before any drawing
    out = Path(args.out) if args.out else Path(args.run_dir) / "plot.png"
    save_run_plot(run, out)
    print(f"wrote {out}" + (f" ({run.note})" if run.note else ""))
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from pathfollow.reports.animation import animate_run, check_options
    from pathfollow.reports.run_plot import load_run

    check_options(Path(args.out), args.fps, args.speedup, args.max_frames)
    run = load_run(args.run_dir)
    info = animate_run(run, args.out, fps=args.fps, speedup=args.speedup, max_frames=args.max_frames)
    bound = f" (speed-up raised from {args.speedup:g} to {info.speedup:.3g} to stay within --max-frames {args.max_frames})" if info.speedup > args.speedup * (1 + 1e-9) else ""
    print(f"wrote {info.path}: {info.frames} frames at {info.fps:g} fps, {info.speedup:.3g}x real time, {info.size_px[0]}x{info.size_px[1]} px{bound}")
    return 0


def add_commands(sub) -> None:
    p = sub.add_parser("plot", help="figure of one run: trajectory, errors, steer, yaw rate, sideslip, speed")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run directory (trace.csv or trace.parquet, and metrics.json)")
    p.add_argument("--out", help="image file (default RUN_DIR/plot.png; the suffix picks the format: png, svg, pdf)")
    p.set_defaults(func=cmd_plot, out_kind="file", out_suffixes=IMAGE_SUFFIXES)  # a file: an earlier plot is replaced

    p = sub.add_parser("animate", help="the car to scale on its path with live steer and lateral-error traces (GIF or MP4)")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run directory (trace.csv or trace.parquet, and metrics.json)")
    p.add_argument("--out", required=True, help="FILE.gif (Pillow) or FILE.mp4 (imageio-ffmpeg, H.264)")
    p.add_argument("--fps", type=number, default=20.0, help="frames per second of the video (default 20)")
    p.add_argument("--speedup", type=number, default=1.0, help="simulated seconds per video second (default 1: real time)")
    p.add_argument("--max-frames", type=integer, default=600, help="most frames written; the speed-up grows to fit (default 600)")
    p.set_defaults(func=cmd_animate, out_kind="file", out_suffixes=(".gif", ".mp4"))
