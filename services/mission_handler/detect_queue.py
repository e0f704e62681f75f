"""The detection queries after the handover: one after each pass flown (a pass may show a
target the survey missed), one at a time, the newest pass covering the older ones, and a
missing detector asked again with back-off before the mission goes on without it."""

from __future__ import annotations

from typing import Any

from schemas.detection import DetectRequest
from schemas.mission import SubareaState
from services.mission_handler.absence import Absent, still_absent


class DetectQueue:
    def __init__(self, service_wait_s: float, log: Any) -> None:
        self.service_wait_s = service_wait_s
        self.log = log
        self.wanted: list[tuple[str, str]] = []  # (during, label) of passes flown since
        self.asked: tuple[str, str] | None = None  # (during, label) in flight
        self.absent: Absent | None = None

    @property
    def busy(self) -> bool:
        """A detection is wanted or on its way: the last pass may yet show a target."""
        return bool(self.wanted) or self.asked is not None

    def after(self, flown: list[SubareaState]) -> None:
        """A detection is wanted after each of these subareas, just flown."""
        self.wanted += [("fill" if s.kind == "fill" else "inspection", s.label) for s in flown]

    def ask(self, t_s: float) -> DetectRequest | None:
        """The query due now, if any: over the passes flown since the last (a fill among them
        makes it a fill's)."""
        if not self.wanted or self.asked is not None:
            return None
        if self.absent is not None and self.absent.waiting(t_s):
            return None
        kinds = {during for during, _ in self.wanted}
        during = "fill" if "fill" in kinds else "inspection"
        label = self.wanted[-1][1]
        self.wanted.clear()
        self.asked = (during, label)
        return DetectRequest(t_s=t_s, during=during, label=label)

    def answered(self) -> None:
        """The query came back with a report."""
        self.asked = None
        self.absent = None

    def failed(self, reason: str, t_s: float) -> str | None:
        """The query came back failed: None while a missing detector is to be asked again;
        else what the mission missed, for its report."""
        asked, self.asked = self.asked, None
        during, label = asked or ("fill", "?")
        if reason.startswith("no_queryable"):
            self.absent, waited, retry_in = still_absent(self.absent, t_s, self.service_wait_s)
            if retry_in is not None:
                self.wanted.insert(0, (during, label))  # older than any flown since
                self.log.warning("detector_absent", label=label, waited_s=round(waited, 1),
                                 retry_in_s=retry_in)
                return None
            reason = f"no detector for {waited:.0f} s"
        self.absent = None
        self.log.warning("detect_failed", label=label, reason=reason)
        return (f"the detection after {label} failed ({reason}): a target it would have "
                f"shown is not inspected")[:300]
