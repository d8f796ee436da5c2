"""Shared pytest set-up.

Hypothesis runs derandomised (the same examples on every run, so CI cannot flake) and writes no
example database into the checkout. ``HYPOTHESIS_PROFILE=explore`` draws fresh random examples
(what a developer runs locally to hunt for new failures).
"""

from hypothesis import settings

settings.register_profile("ci", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False, database=None)
settings.load_profile(__import__("os").environ.get("HYPOTHESIS_PROFILE", "ci"))
