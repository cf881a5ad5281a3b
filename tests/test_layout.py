"""Issue 28: the layout's seams. No private name is taken across a folder, every subpackage says what is
public, the FMU export is one package above the experiments, and the old controller-FMU path still loads."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "pathfollow"
SUBPACKAGES = sorted(p.parent for p in PACKAGE.glob("*/__init__.py"))


def _module(path: Path) -> str:
    parts = ["pathfollow", *path.relative_to(PACKAGE).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _folder(module: str) -> str:
    """The package a module stands in (a package's own folder for a package)."""
    return module if (PACKAGE.parent / module.replace(".", "/")).is_dir() else module.rpartition(".")[0]


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def private_names_across_folders(path: Path, source: str | None = None) -> list[str]:
    """``from pathfollow.X.y import _name`` and ``y._name`` reads of a pathfollow module, where y is in
    another folder than ``path``: a lower layer's internals that the importer then depends on."""
    tree = ast.parse(path.read_text(encoding="utf-8") if source is None else source)
    here = _folder(_module(path)) if path.name != "__init__.py" else _module(path)
    modules: dict[str, str] = {}  # local name -> the pathfollow module it is
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("pathfollow") and node.level == 0:
            for alias in node.names:
                full = f"{node.module}.{alias.name}"
                if (PACKAGE.parent / full.replace(".", "/")).with_suffix(".py").exists():
                    modules[alias.asname or alias.name] = full
                elif _private(alias.name) and _folder(node.module) != here:
                    found.append(f"{path.name}:{node.lineno} from {node.module} import {alias.name}")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("pathfollow.") and alias.asname:
                    modules[alias.asname] = alias.name
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _private(node.attr) and isinstance(node.value, ast.Name) and node.value.id in modules:
            owner = modules[node.value.id]
            if _folder(owner) != here:
                found.append(f"{path.name}:{node.lineno} {owner}.{node.attr}")
    return found


def test_the_scan_sees_a_private_name_taken_across_folders():
    """The check itself can fail: the two shapes it looks for, in a module as if in experiments/."""
    probe = PACKAGE / "experiments" / "layout_probe.py"
    source = ("from pathfollow.sim.kernel import _observe\nfrom pathfollow.sim import kernel\nkernel._KERNELS\n"
              "from pathfollow.experiments.case import _field\n")
    assert private_names_across_folders(probe, source) == [
        "layout_probe.py:1 from pathfollow.sim.kernel import _observe",
        "layout_probe.py:3 pathfollow.sim.kernel._KERNELS"]  # its own folder's _field is its own business


def test_no_private_name_is_taken_across_a_folder():
    found = [hit for path in sorted(PACKAGE.rglob("*.py")) for hit in private_names_across_folders(path)]
    assert found == []


@pytest.mark.parametrize("package", SUBPACKAGES, ids=lambda p: p.name)
def test_every_subpackage_says_what_is_public(package):
    doc = ast.get_docstring(ast.parse((package / "__init__.py").read_text(encoding="utf-8")))
    assert doc and "Public:" in doc, f"{package.name}/__init__.py: a docstring with its public names"


def test_the_fmu_export_is_one_package_above_the_experiments():
    """fmi/ builds FMUs of a resolved case (experiments) and of our plant; nothing at or below the
    experiments imports it, so the plant side (an FMU *as* a plant) stays a model in models/fmu_plant.py."""
    assert sorted(p.name for p in (PACKAGE / "fmi").glob("*.py")) == [
        "__init__.py", "c_fmu.py", "c_laws.py", "c_model.py", "c_plant_fmu.py", "controller_fmu.py", "controller_runtime.py", "controller_slave.py", "host_check.py",
        "model_description.py", "plant_fmu.py", "plant_slave.py", "pythonfmu_build.py", "si_units.py"]
    below = ("params", "paths", "models", "controllers", "observers", "scenarios", "sim", "metrics", "experiments")
    importers = [str(p.relative_to(PACKAGE)) for folder in below for p in (PACKAGE / folder).rglob("*.py")
                 if "pathfollow.fmi" in p.read_text(encoding="utf-8")]
    assert importers == []
    assert not (PACKAGE / "sim" / "plant_fmu.py").exists() and (PACKAGE / "models" / "fmu_plant.py").exists()


def test_controller_fmus_built_before_the_move_still_find_their_runtime():
    """An exported FMU's script imports pathfollow.fmi_export.runtime from the host: the same objects."""
    from pathfollow.fmi import controller_runtime
    from pathfollow.fmi_export import runtime as old

    assert (old.INPUTS, old.SPEC_FILE, old.ControllerRuntime) == (controller_runtime.INPUTS, controller_runtime.SPEC_FILE,
                                                                  controller_runtime.ControllerRuntime)


def test_check_input_file_lives_in_io():
    import pathfollow.io as io
    from pathfollow.errors import ValidationError
    from pathfollow.paths import builders

    assert not hasattr(builders, "check_input_file")
    with pytest.raises(ValidationError) as err:
        io.check_input_file("--path", PACKAGE)
    assert err.value.field == "--path" and "directory" in err.value.allowed
    assert io.check_input_file("--path", PACKAGE / "io.py") == PACKAGE / "io.py"
