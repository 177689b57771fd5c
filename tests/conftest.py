"""Shared test configuration.

Hypothesis deadlines are disabled: the first call of a compiled function loads (or
compiles) its numba cache, which is not a property of the code under test.  With ``CI`` set
in the environment the ``ci`` profile also derandomizes every property test and keeps no
example database, so a CI run is the same every time (``tests/test_fuzz.py`` is derandomized
in any case); ``HYPOTHESIS_PROFILE`` selects a profile explicitly.
"""

import os

from hypothesis import settings

settings.register_profile("quadswarm", deadline=None, print_blob=True)
settings.register_profile("ci", parent=settings.get_profile("quadswarm"), derandomize=True, database=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI") else "quadswarm"))
