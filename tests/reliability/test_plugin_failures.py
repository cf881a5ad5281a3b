"""Issue 29: a plugin controller that returns something other than a steer angle (a string, a list,
None, a complex number, an array, a bool) or raises in ``compute`` was a traceback and exit 1 (and a
string such as ``"0.1"`` was taken as a number by ``float()``); a plugin that fails to import was a
traceback. Now: the run's named error (``ControllerError``: one line naming the controller and what
it returned, exit 1; a sweep's error row), and exit 2 naming ``--plugin``, the error and its line.
Gains and records nested thousands deep (a RecursionError traceback) are refused or re-run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pathfollow.cli import main
from pathfollow.errors import ControllerError, steer_command

_PLUGIN = '''
import dataclasses
import numpy as np
import pathfollow as pf


@dataclasses.dataclass(frozen=True)
class ReturnsParams(pf.Params):
    kind = "returns-{name}"
    k: float = pf.param(1.0, "-", "unused")


@pf.register_controller
class Returns(pf.Controller):
    name = "returns-{name}"
    description = "returns {value} from compute"
    params_type = ReturnsParams

    def compute(self, m):
        {body}
'''

BAD = {"str": "return 'abc'", "numeric-str": "return '0.1'", "list": "return [0.1]", "none": "return None", "complex": "return 0.1 + 0j",
       "array": "return np.array([0.01, 0.02])", "bool": "return True", "raises": "raise ValueError('no steer today')"}
GOOD = {"int": "return 0", "float64": "return np.float64(0.0)", "zero-d-array": "return np.array(0.0)", "float32": "return np.float32(0.0)"}


def _plugin(tmp_path, name: str, body: str):
    path = tmp_path / f"returns_{name.replace('-', '_')}.py"
    path.write_text(_PLUGIN.format(name=name, value=body, body=body))
    return path


@pytest.mark.parametrize("name", BAD)
def test_a_plugin_returning_no_steer_angle_is_the_runs_named_error(tmp_path, capsys, name):
    plugin = _plugin(tmp_path, name, BAD[name])
    code = main(["--plugin", str(plugin), "run", "--scenario", "straight", "--speed-kmh", "60", "--controller", f"returns-{name}",
                 "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert code == 1, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert f"controller 'returns-{name}'" in lines[0]
    if name == "raises":
        assert "raised ValueError('no steer today') in compute at" in lines[0] and plugin.name in lines[0]
    else:
        assert "returned" in lines[0] and "a real number" in lines[0]


def test_a_sweep_keeps_a_plugins_bad_return_as_the_cases_error_row(tmp_path, capsys):
    plugin = _plugin(tmp_path, "list-in-sweep", BAD["list"])
    out = tmp_path / "sweep"
    code = main(["--plugin", str(plugin), "sweep", "--scenario", "straight", "--speed-kmh", "60", "--controller", "returns-list-in-sweep",
                 "--param", "controller.k=1,2", "--workers", "1", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    records = [json.loads(p.read_text()) for p in (out / "cases").glob("*.json")]
    assert len(records) == 2 and all(r["status"] == "error" and "returned [0.1] (list)" in r["error"] for r in records), records


@pytest.mark.parametrize("name", GOOD)
def test_a_plugin_returning_a_real_number_of_another_type_runs(tmp_path, capsys, name):
    plugin = _plugin(tmp_path, name, GOOD[name])
    code = main(["--plugin", str(plugin), "run", "--scenario", "straight", "--speed-kmh", "60", "--controller", f"returns-{name}",
                 "--out", str(tmp_path / "run")])
    assert code == 0, capsys.readouterr().err
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["status"] == "completed"


def test_steer_command_against_each_kind_of_value():
    for value, expected in [(0.1, 0.1), (1, 1.0), (np.float32(0.5), 0.5), (np.array(0.25), 0.25), (np.int64(0), 0.0)]:
        assert steer_command(value, "c") == expected and type(steer_command(value, "c")) is float
    for value in ("0.1", [0.1], None, 1j, np.array([0.1]), True, np.bool_(True), {"steer": 0.1}):
        with pytest.raises(ControllerError, match="controller 'c' returned"):
            steer_command(value, "c")


def test_a_plugin_that_fails_to_import_is_exit_2_naming_it(tmp_path, capsys):
    broken = tmp_path / "broken_plugin.py"
    broken.write_text("x = 1\nimport no_such_module_anywhere\n")
    assert main(["--plugin", str(broken), "controllers"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert "--plugin" in err and "failed to import: ModuleNotFoundError" in err and "broken_plugin.py:2" in err
    raising = tmp_path / "raising_plugin.py"
    raising.write_text("raise RuntimeError('plugin set-up failed')\n")
    assert main(["--plugin", str(raising), "controllers"]) == 2
    assert "failed to import: RuntimeError: plugin set-up failed" in capsys.readouterr().err


def _deep(n: int) -> str:
    return '{"a":' * n + "1" + "}" * n


def test_gains_nested_thousands_deep_are_exit_2(tmp_path, capsys):
    gains = tmp_path / "deep.json"
    gains.write_text(_deep(5000))
    assert main(["run", "--scenario", "straight", "--speed-kmh", "60", "--controller", "stanley", "--gains", str(gains),
                 "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert "--gains" in err and "Traceback" not in err and err.count("\n") == 1, err


def test_a_case_record_nested_thousands_deep_is_run_again(tmp_path, capsys):
    out = tmp_path / "sweep"
    argv = ["sweep", "--scenario", "straight", "--speed-kmh", "60", "--controller", "stanley", "--param", "controller.k=1,2", "--workers", "1",
            "--out", str(out)]
    assert main(argv) == 0
    first = sorted((out / "cases").glob("*.json"))[0]
    first.write_text(_deep(5000))
    capsys.readouterr()
    assert main(argv) == 0
    assert json.loads(first.read_text())["status"] == "completed"
