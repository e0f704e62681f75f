"""How many examples an expensive property test draws (a survey, a planned path or a flight
each, a tenth of a second to a second apiece), in one place.

The whole suite (`make test`, which CI runs) draws each test's full count. `make test-fast`
loads the hypothesis profile "fast" (tests/conftest.py) for the edit-test loop, and there these
tests draw a quarter of it, at least two: every property is still tested, on fewer random
cases. Explicit examples (`@example`) and the cases hypothesis's database kept both run in
either profile. Cheap tests keep their own `@settings` and the same count in both.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from hypothesis import HealthCheck, settings

FAST_PROFILE = "fast"


def fast() -> bool:
    """Whether the edit-test loop's profile is loaded (pytest's --hypothesis-verbosity makes a
    child of it named "fast-with-...")."""
    name = settings.get_current_profile_name()
    return name == FAST_PROFILE or name.startswith(FAST_PROFILE + "-with-")


def count(n: int) -> int:
    """The number of examples a test worth `n` in the whole suite draws under this profile."""
    return max(2, math.ceil(n / 4)) if fast() else n


def examples(n: int, *, suppress: Iterable[HealthCheck] = ()) -> settings:
    """Settings for an expensive property test worth `n` examples in the whole suite; no
    deadline (tests do not time things), and `suppress` the health checks it must."""
    return settings(max_examples=count(n), deadline=None, suppress_health_check=list(suppress))
