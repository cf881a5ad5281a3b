"""``pathfollow fmu export --runtime c``: a standalone FMI 2.0 co-simulation controller FMU, no Python at run time.

For the laws with a C port (:data:`pathfollow.fmi.c_laws.C_LAWS`: ``stanley``, ``smc``,
``sta``, ``sta-literal``, ``lqr``, ``sta-rate``) the export writes C source from the package's templates
(``pathfollow/fmi/c``: the FMI 2.0 functions in ``pathfollow_fmu.c``, the law in ``law_*.c``,
optionally the ``sto`` sideslip observer in ``observer_sto.c``) plus one generated header,
``pathfollow_model.h``, with the variables, their start values (the case's gains) and the
nominal vehicle's derived constants and the control period as exact hexadecimal literals;
it compiles them with the system C compiler (``$CC``, else ``cc``, else ``gcc``) into
``binaries/linux64/<model>.so`` and zips that with ``sources/`` (buildable again with
``cc -shared -fPIC -O2 -ffp-contract=off pathfollow_fmu.c -lm``) and ``modelDescription.xml``.

The interface is the Python-hosted FMU's (:mod:`pathfollow.fmi.controller_fmu`), so a master
can swap them: inputs the :class:`Measurement` fields but ``t`` (the communication point),
output ``steer_cmd`` (rad) then the controller's diagnostics, the gains as tunable parameters
(a change restarts the law's state at the next step) but those baked into tables at export (the
LQR's weights, behind its Riccati gains; every sta-rate parameter, behind its packed vector and the
feed-forward tables of the FMU's reference path, ``--scenario``/``--path``), which are constants. Beyond it: ``UnitDefinitions``, units
and descriptions on every variable, a ``DefaultExperiment`` (step = the control period),
outputs declared ``initial="exact"`` with start 0 (what they read before the first step), the
nominal car and control period as ``local`` constants, and, with ``observer=True`` (laws that
use beta), the ``sto`` observer inside the FMU: its gains as parameters ``sto_*``, its
estimate as output ``beta_est``, the ``beta`` input then unused.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from typing import Any

from pathfollow.errors import ValidationError
from pathfollow.fmi.c_laws import C_LAWS, c_literal, observer_constants
from pathfollow.fmi.c_model import Var, model_description, variables

TEMPLATES = Path(__file__).with_name("c")
TEMPLATE_FILES = ("pathfollow_fmu.c", "fmi2_skeleton.h", "law_common.h", "fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h", "LICENSE-FMI.txt")
PLATFORM = "linux64"


def c_controllers() -> tuple[str, ...]:
    """The controllers that have a standalone (C) FMU."""
    return tuple(C_LAWS)


def find_compiler() -> str:
    """The C compiler the export uses: ``$CC``, else ``cc``, else ``gcc`` on PATH."""
    named = os.environ.get("CC")
    for name in ([named] if named else ["cc", "gcc"]):
        found = shutil.which(name)
        if found:
            return found
    raise ValidationError("C compiler", named or "cc/gcc", "not found on PATH: a standalone FMU is compiled at export; install gcc "
                          "(or set CC), or export the Python-hosted FMU with --runtime python")


def c_toolchain() -> bool:
    """Whether a standalone FMU can be built here (linux64 and a C compiler found)."""
    try:
        _check_platform()
        find_compiler()
    except ValidationError:
        return False
    return True


def _check_platform() -> None:
    import platform

    if not (sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")):
        raise ValidationError("--runtime", "c", f"standalone FMUs are built for {PLATFORM} only (this is {sys.platform} {platform.machine()}): "
                              "use --runtime python")


def export_c_controller_fmu(case, out: Path, *, observer: bool = False) -> Path:
    """Build ``out`` (an ``.fmu``) for the case's controller, gains, nominal car and control period: C, compiled here."""
    from pathfollow.controllers.base import ControlContext
    from pathfollow.experiments.case import resolve

    out = Path(out)
    if out.suffix != ".fmu":
        raise ValidationError("--out", str(out), "must name a .fmu file")
    if case.controller not in C_LAWS:
        from pathfollow.controllers.registry import controller_class

        controller_class(case.controller)  # an unknown name: that error first
        raise ValidationError("--runtime", "c", f"controller {case.controller!r} has no C port; standalone FMUs exist for "
                              f"{', '.join(C_LAWS)} (use --runtime python for the others)")
    _check_platform()
    compiler = find_compiler()
    resolved = resolve(case)
    controller = resolved.controller
    assert controller is not None  # a case with a controller (not an outside agent's)
    if observer and not controller.needs_beta:
        raise ValidationError("--observer", "sto", f"controller {case.controller!r} does not use the sideslip beta: no observer to build in")
    context = ControlContext(path=resolved.path, vehicle=case.nominal_vehicle, control_dt=case.sim.control_dt)
    controller.reset(context)
    obs = None
    if observer:
        from pathfollow.observers.registry import make_observer

        obs = make_observer("sto")
        obs.reset(context)
    law = C_LAWS[case.controller]
    vars_ = variables(type(controller), controller.params, law, obs, case.nominal_vehicle, case.sim.control_dt)
    name = "pathfollow_" + "".join(ch if ch.isalnum() else "_" for ch in case.controller)
    constants: dict[str, Any] = {"PF_CONTROL_DT": float(case.sim.control_dt), **law.constants(controller)}
    if obs is not None:
        constants.update(observer_constants(obs))
    header_body = _header_body(vars_, law, constants, law.tables(controller), observer=obs is not None)
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "pathfollow-fmu:" + name + "\n" + header_body)) + "}"
    header = f'/* generated by pathfollow fmu export --runtime c: {name} */\n#define PF_MODEL_IDENTIFIER "{name}"\n#define PF_GUID "{guid}"\n' + header_body
    description = f"pathfollow {case.controller} controller, standalone C (no Python at run time): {type(controller).description}"
    if obs is not None:
        description += "; sideslip from the built-in sto observer (the beta input is not used)"
    xml = model_description(name, guid, description, vars_, case.sim.control_dt, [*TEMPLATE_FILES[:1]])
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="pathfollow_cfmu_") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for f in (*TEMPLATE_FILES, law.source, *law.extra_sources, *(["observer_sto.c"] if obs is not None else [])):
            shutil.copyfile(TEMPLATES / f, src / f)
        (src / "pathfollow_model.h").write_text(header)
        binary = Path(tmp) / f"{name}.so"
        _compile(compiler, src, binary)
        part = out.with_name(out.name + ".part")
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", xml)
            z.write(binary, f"binaries/{PLATFORM}/{name}.so")
            for source in sorted(src.iterdir()):
                z.write(source, f"sources/{source.name}")
        part.replace(out)
    return out


def _compile(compiler: str, src: Path, binary: Path, main: str = "pathfollow_fmu.c") -> None:
    """Build ``binary`` from the one translation unit ``main`` in ``src`` (it includes the rest)."""
    cmd = [compiler, "-shared", "-fPIC", "-O2", "-std=c99", "-ffp-contract=off", "-fvisibility=hidden", "-o", str(binary), main, "-lm"]
    try:
        done = subprocess.run(cmd, cwd=src, capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise ValidationError("C compiler", compiler, f"could not run: {exc}") from None
    if done.returncode != 0:
        raise ValidationError("C compiler", compiler, f"failed to build the FMU (exit {done.returncode}): {done.stderr.strip()[-1500:]}")


def _header_body(vars_: list[Var], law, constants: dict[str, Any], tables: dict[str, list[float]], *, observer: bool) -> str:
    reals = [v for v in vars_ if v.type == "Real"]
    ints = [v for v in vars_ if v.type == "Integer"]
    bools = [v for v in vars_ if v.type == "Boolean"]
    by_name = {v.name: v for v in reals}
    n_diag = sum(1 for v in reals if v.causality == "output" and v.name not in ("steer_cmd", "beta_est"))
    lines = [f'#define PF_LAW_SOURCE "{law.source}"']
    if observer:
        lines += ['#define PF_OBSERVER_SOURCE "observer_sto.c"', f"#define PF_VR_BETA_EST {by_name['beta_est'].vr}"]
    lines += [f"#define PF_N_REALS {len(reals)}", f"#define PF_N_INTEGERS {len(ints)}", f"#define PF_N_BOOLEANS {len(bools)}",
              f"#define PF_N_STATE {law.n_state}", f"#define PF_N_DIAG {n_diag}", f"#define PF_N_OSTATE {5 if observer else 0}",
              f"#define PF_VR_STEER_CMD {by_name['steer_cmd'].vr}", f"#define PF_VR_DIAG0 {by_name['steer_cmd'].vr + 1}",
              f"#define PF_VR_BETA {by_name['beta'].vr}"]
    lines += [f"#define {k} {c_literal(v)}" for k, v in constants.items()]
    prefix = {"Real": "VR_", "Integer": "VI_", "Boolean": "VB_"}
    lines += [f"#define {prefix[v.type]}{v.name} {v.vr}" for v in vars_ if v.causality != "output" or v.name == "steer_cmd"]
    kind = {"input": 1, "output": 2, "parameter": 3, "local": 4}
    check = {"positive": 1, "non_negative": 2}

    def array(ctype: str, name: str, items: list[str]) -> str:
        return f"static const {ctype} {name}[] = {{{', '.join(items + ['0'])}}};"

    lines.append(array("double", "pf_real_start", [c_literal(float(v.start)) for v in reals]))
    lines.append(array("unsigned char", "pf_real_kind", [str(kind[v.causality]) for v in reals]))
    lines.append(array("unsigned char", "pf_real_check", [str(check.get(v.check, 0)) for v in reals]))
    for ctype, label, group in (("int", "integer", ints), ("int", "boolean", bools)):
        lines.append(array(ctype, f"pf_{label}_start", [str(int(v.start)) for v in group]))
        lines.append(array("unsigned char", f"pf_{label}_settable", ["1" if v.causality == "parameter" else "0" for v in group]))
    for label, group in (("real", reals), ("integer", ints), ("boolean", bools)):
        lines.append(f"static const char *const pf_{label}_name[] = {{{', '.join([_c_string(v.name) for v in group] + ['0'])}}};")
    for name, values in tables.items():
        lines.append(array("double", name, [c_literal(x) for x in values]))
    return "\n".join(lines) + "\n"


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'

