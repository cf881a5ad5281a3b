"""FMI 2.0 co-simulation export of pathfollow controllers (pythonfmu); see :mod:`.controller_fmu`."""
