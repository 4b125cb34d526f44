"""Test-suite settings shared by every test module.

Property tests (hypothesis) are derandomized by default: the examples come from a seed fixed
per test, so a run on a fresh clone draws the same cases as every other machine and a failure
is reproducible. To explore new cases, run ``pytest --hypothesis-profile=explore``; a failing
example it finds becomes a case of the deterministic run (add it with ``@example``).
"""

from hypothesis import settings

settings.register_profile("default", derandomize=True, deadline=None)
settings.register_profile("explore", derandomize=False, deadline=None, max_examples=500)
settings.load_profile("default")
