"""FMI 2.0 co-simulation export (standalone C, or pythonfmu): a controller, or our dual-track plant, as an FMU.

Public:

- :func:`pathfollow.fmi.controller_fmu.export_controller_fmu` (``pathfollow fmu export``): a case's
  controller, gains, path and nominal car as a controller FMU; :func:`~pathfollow.fmi.controller_fmu.fmu_spec`
  the JSON it carries.
- :func:`pathfollow.fmi.c_fmu.export_c_controller_fmu` (``pathfollow fmu export --runtime c``, the default
  for ``stanley``, ``smc``, ``sta``, ``sta-literal``, ``lqr``, ``sta-rate``): a standalone controller FMU in C, compiled
  at export, no Python at run time (``c_laws.py``: what each C port takes from pathfollow; ``c_model.py``:
  its variables and modelDescription.xml; the C templates in ``c/``).
- :func:`pathfollow.fmi.plant_fmu.build_dual_track_fmu` (``pathfollow plant-fmu --runtime python``): our ``dual-track``
  plant as a plant FMU (pythonfmu); :func:`pathfollow.fmi.c_plant_fmu.build_dual_track_c_fmu` (``--runtime c``, what
  ``auto`` picks where a C compiler is found): the same plant, standalone C (``c/dual_track.c``, ``c/plant_fmu.c``).
- :class:`pathfollow.fmi.controller_runtime.ControllerRuntime`: what a controller FMU runs in the host's Python.

``controller_slave.py`` and ``plant_slave.py`` are the FMUs' scripts and ``host_check.py`` the check
they share that the host's Python imports pathfollow (copied into each FMU, not imported here);
``pythonfmu_build.py`` builds either with pythonfmu and ``model_description.py`` completes its XML
(units by their SI exponents, ``si_units.py``; descriptions; default experiment; initial unknowns). This is the export side, layered above the experiments; an FMU used *as* a plant
(``--plant fmu:FILE.fmu``) is a vehicle model and lives in :mod:`pathfollow.models.fmu_plant`.
"""
