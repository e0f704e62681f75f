"""Scoring in truth (issue 25): a mission report held against its scenario's ground truth, for
tests, benchmarks and campaigns. Nothing of the vehicle imports it; `score` is the entry point.
"""

from scoring.score import score

__all__ = ["score"]
