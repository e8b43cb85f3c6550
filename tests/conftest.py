"""Suite-wide settings: Hypothesis draws the same examples on every run (a CI failure
reproduces locally) and keeps no example database in the working tree."""

from hypothesis import settings

settings.register_profile("adaptrack", derandomize=True, database=None)
settings.load_profile("adaptrack")
