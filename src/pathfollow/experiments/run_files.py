"""A run's files: ``trace.csv`` (or the compressed ``trace.parquet``) and ``metrics.json``,
replaced as a set or not at all (:class:`pathfollow.outputs.RunStaging`), the trace streamed to
disk for a run of any length (issue 14 items 2 and 11)."""

from __future__ import annotations

from pathlib import Path

from pathfollow.errors import ValidationError
from pathfollow.experiments.case import Case, ResolvedCase, RunOutput, run_case, run_record


def write_run(out_dir: Path, output: RunOutput, *, trace_format: str = "csv") -> None:
    """The trace (``trace.csv``, one row per controller sample, or the compressed ``trace.parquet`` of
    :func:`pathfollow.io.write_trace_parquet`) and ``metrics.json`` in ``out_dir``, replaced as a set
    (:class:`pathfollow.outputs.RunStaging`: written beside, metrics.json renamed in last)."""
    from pathfollow import io as pio
    from pathfollow.outputs import RunStaging

    if trace_format not in ("csv", "parquet"):
        raise ValidationError("trace_format", trace_format, "must be csv or parquet")
    with RunStaging(Path(out_dir)) as staging:
        names = [f"trace.{trace_format}"]
        if trace_format == "parquet":
            from pathfollow.sim.trace_buffer import TRACE_UNITS

            pio.write_trace_parquet(staging.file("trace.parquet"), output.result.columns, TRACE_UNITS)
        else:
            pio.write_trace(staging.file("trace.csv"), output.result.columns)
        pio.write_json(staging.file("metrics.json"), {**output.metrics, **run_record(output.case)})
        staging.commit((*names, "metrics.json"))


def run_to_dir(case: Case | ResolvedCase, out_dir: Path) -> RunOutput:
    """Run a case with its trace streamed to ``out_dir/trace.csv`` in chunks (memory flat in the trace),
    then ``metrics.json``; the pair replaces an older one as a set, or not at all."""
    from pathfollow import io as pio
    from pathfollow.outputs import RunStaging

    with RunStaging(Path(out_dir)) as staging:
        writer = pio.TraceWriter(staging.file("trace.csv"))
        try:
            output = run_case(case, trace_sink=writer)
        except BaseException:
            writer.abort()  # the staging directory goes with it
            raise
        writer.close()
        pio.write_json(staging.file("metrics.json"), {**output.metrics, **run_record(output.case)})
        staging.commit(("trace.csv", "metrics.json"))
    output.result.trace_file = str(Path(out_dir) / "trace.csv")
    return output
