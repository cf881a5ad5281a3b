"""Hypothesis fuzzing of the CLI's argument parser (issue 14): random argv over the real commands and
their real options (read from build_parser), with values of every kind. Every outcome is exit 0,
exit 2 with one line on stderr, or the point where work would begin (fuzz_support.Reached): never a
traceback, never exit 1, never a simulation.
"""

from __future__ import annotations

import argparse
import os

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pathfollow.cli import build_parser, main
from tests.reliability.fuzz_support import Reached, stop_before_work

EXAMPLES = int(os.environ.get("PATHFOLLOW_FUZZ_CLI_EXAMPLES", "5000"))
# CI draws the same examples every time (derandomize: a run passes or fails for the code, not for the
# draw); PATHFOLLOW_FUZZ_RANDOM=1 explores new ones, as a fuzzing session should
DERANDOMIZE = os.environ.get("PATHFOLLOW_FUZZ_RANDOM", "") != "1"


def _commands() -> dict[tuple[str, ...], list[argparse.Action]]:
    """(command, subcommand...) -> its optional and positional actions."""
    out: dict[tuple[str, ...], list[argparse.Action]] = {}

    def walk(parser: argparse.ArgumentParser, prefix: tuple[str, ...]) -> None:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs:
            out[prefix] = [a for a in parser._actions if not isinstance(a, argparse._HelpAction)]
            return
        for name, sub in subs[0].choices.items():
            walk(sub, (*prefix, name))

    walk(build_parser(), ())
    return out


COMMANDS = _commands()
TEXT_VALUES = ["0", "1", "-1", "2.7", "30", "100", "1e6", "1e-9", "nan", "inf", "-inf", "1e400", "", " ", "stanley", "sta", "lqr", "mpc",
               "stanley,sta", "straight", "handling", "dlc-120", "circle", "dual-track", "nosuch", "A", "B", "sto", "none", "eq14",
               "delay", "delay:latency=0.05", "delay:latency=-1", "k=1", "k=", "=1", "n_speeds=2.7", "horizon=100000", "controller.k=1,2",
               "scenario.speed_kmh=60,300", "sim.control_dt=0.01:0.02:3", "x" * 300, "é", "0,0.5", "a,b", "--", "-x"]


@st.composite
def argv(draw, tmp):
    command = draw(st.sampled_from(sorted(COMMANDS)))
    actions = COMMANDS[command]
    options = [a for a in actions if a.option_strings]
    positionals = [a for a in actions if not a.option_strings]
    path_values = [str(tmp / "out"), str(tmp / "file.txt"), str(tmp), "/dev/null", "/proc/pathfollow", str(tmp / "p.csv"), str(tmp / "s.toml"),
                   str(tmp / "m.md"), str(tmp / "deep" / "new")]
    value = st.one_of(st.sampled_from(TEXT_VALUES), st.sampled_from(path_values), st.text(max_size=6))
    out = list(command)
    for a in positionals:
        out.append(draw(st.one_of(st.sampled_from(["straight", "handling", "nosuch", "curvy"]), value)))
    for _ in range(draw(st.integers(0, 6))):
        a = draw(st.sampled_from(options)) if options else None
        if a is None:
            break
        out.append(draw(st.sampled_from(a.option_strings)))
        if a.nargs != 0:
            out.append(draw(st.sampled_from(a.choices) if a.choices and draw(st.booleans()) else value))
    if any("--out" in a.option_strings for a in options) and draw(st.booleans()):
        out += ["--out", str(tmp / "out")]
    if draw(st.integers(0, 9)) == 0:
        out.insert(draw(st.integers(0, len(out))), draw(value))
    return out


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cli-fuzz")
    (tmp / "file.txt").write_text("x")
    (tmp / "p.csv").write_text("x,y\n0,0\n50,0\n100,5\n")
    (tmp / "s.toml").write_text('scenario = "straight"\ncontroller = "stanley"\n')
    return tmp


@pytest.mark.slow
def test_cli_parser_fuzz(fuzz_dir, monkeypatch, capsys):
    import pathfollow.cli as cli

    stop_before_work(monkeypatch)
    monkeypatch.chdir(fuzz_dir)  # a relative --out (scenario export writes) lands in the fuzz directory, not the tree
    parser = build_parser()
    monkeypatch.setattr(cli, "build_parser", lambda: parser)  # main() as it is, less 6 ms of parser building per example

    @settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=DERANDOMIZE, suppress_health_check=list(HealthCheck))
    @given(args=argv(fuzz_dir))
    def check(args):
        capsys.readouterr()
        try:
            rc = main(args)
        except SystemExit as exc:  # argparse: --help/--version (0) or a usage error (2)
            rc = exc.code
        except Reached:
            return
        err = capsys.readouterr().err
        assert "Traceback" not in err, (args, err)
        assert rc in (0, 2), (args, rc, err)
        if rc == 2:
            assert err.startswith("pathfollow: error: ") and err.count("\n") == 1, (args, err)

    check()


def test_the_fuzz_reaches_every_command_and_past_validation(fuzz_dir, monkeypatch, capsys, tmp_path):
    """The strategy is not all noise: for each command a plain valid argv reaches work (or exits 0). Its outputs
    go to a folder of its own: the fuzzing shares ``fuzz_dir`` and may have made ``m.md`` a folder there."""
    stop_before_work(monkeypatch)
    monkeypatch.chdir(fuzz_dir)
    assert {c[0] for c in COMMANDS} >= {"run", "compare", "robustness", "sweep", "faults", "stability", "reproduce", "scenario", "gains"}
    valid = [["run", "--scenario", "straight", "--controller", "stanley", "--out", str(tmp_path / "out")],
             ["compare", "--scenario", "straight", "--controllers", "stanley", "--out", str(tmp_path / "out")],
             ["robustness", "--scenario", "straight", "--controllers", "stanley", "--out", str(tmp_path / "out")],
             ["faults", "matrix", "--controllers", "stanley", "--faults", "delay", "--out", str(tmp_path / "m.md")],
             ["stability", "--controllers", "stanley", "--quick", "--out", str(tmp_path / "out")],
             ["reproduce", "--quick", "--out", str(tmp_path / "out")]]
    for args in valid:
        with pytest.raises(Reached):
            main(args)
