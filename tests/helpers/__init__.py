"""Helpers the tests (and the scan-matching bench) share: ``scan_scenes`` (a ray caster for
synthetic LMS511 scans with known answers) and ``scans`` (rendering and detecting on the
default rig in one call). Import them as ``tests.helpers.<module>``; the fixtures built on
them are in ``tests/conftest.py``."""
