"""Test-suite settings: property tests draw the same examples on every run (a CI run is reproducible)."""

from hypothesis import settings

settings.register_profile("reproducible", derandomize=True, print_blob=True)
settings.load_profile("reproducible")
