"""Shared test configuration.

Hypothesis deadlines are disabled: the first call of a compiled function loads (or
compiles) its numba cache, which is not a property of the code under test.
"""

from hypothesis import settings

settings.register_profile("quadswarm", deadline=None, print_blob=True)
settings.load_profile("quadswarm")
