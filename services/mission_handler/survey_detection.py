"""The survey's detection, waited for after the handover: the newest report heard, the
bathymetry published just before it (on another key, so it may come a moment later), and
when the wait has lasted too long for the mission to go on."""

from __future__ import annotations

import math

from schemas.bathymetry import BathymetryModel
from schemas.detection import DetectionReport

BATHYMETRY_WAIT_WALL_S = 1.0
KEEP_AHEAD_WAIT_WALL_S = 0.5  # between looks at the path ahead while detection runs


class SurveyDetection:
    def __init__(self, report: DetectionReport | None) -> None:
        self.report = report  # the newest heard (a resumed handler's: the checkpoint's)
        self.report_wall_s: float | None = None  # when it was heard
        self.bathymetry: BathymetryModel | None = None
        self._looked_wall_s = math.inf  # the last look at the path ahead while waiting
        self._bathymetry_until_wall_s = -math.inf  # no query before, without bathymetry

    def heard(self, report: DetectionReport, wall_s: float) -> bool:
        """A report; True when it is newer than the newest heard."""
        if self.report is not None and report.seq <= self.report.seq:
            return False
        self.report = report
        self.report_wall_s = wall_s
        return True

    def ready(self, wall_s: float) -> bool:
        """The report is here, and the bathymetry too, or a moment has passed without it."""
        if self.report is None:
            return False
        return self.bathymetry is not None or self.report_wall_s is None \
            or wall_s - self.report_wall_s >= BATHYMETRY_WAIT_WALL_S

    def waiting_from(self, wall_s: float, resumed: bool = False) -> None:
        """The wait starts. A resumed handler's bathymetry is retained on the bus, on its way:
        its first query waits for it as a fresh mission does."""
        self._looked_wall_s = wall_s
        if resumed:
            self._bathymetry_until_wall_s = wall_s + BATHYMETRY_WAIT_WALL_S

    def look_due(self, wall_s: float) -> bool:
        """Time to look at the path ahead again (every half wall second of the wait)."""
        if wall_s - self._looked_wall_s < KEEP_AHEAD_WAIT_WALL_S:
            return False
        self._looked_wall_s = wall_s
        return True

    def bathymetry_due(self, wall_s: float) -> bool:
        """A resumed handler's bathymetry may still come: its queries wait."""
        return self.bathymetry is None and wall_s < self._bathymetry_until_wall_s


def no_detection(waited_s: float, limit_s: float) -> str:
    return (f"no detection within {waited_s:.0f} s of the handover (the limit: {limit_s:g} s): "
            f"the detector did not report, and the handler has no soundings to find targets "
            f"or gaps with; nothing was inspected or filled")
