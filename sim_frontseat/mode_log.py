"""A frontseat's mode with its timeline and the events not yet published: what every
frontseat keeps, ours and the bridge that tells our modes from DUNE's states."""

from __future__ import annotations

from dataclasses import dataclass, field

from schemas.frontseat import FrontseatEvent, Mode
from schemas.timeline import TimelineEntry


@dataclass(kw_only=True)
class ModeLog:
    mode: Mode = Mode.DIVE
    mode_since_s: float = 0.0
    timeline: list[TimelineEntry] = field(
        default_factory=lambda: [TimelineEntry(t=0.0, mode=Mode.DIVE, reason="mission start")])
    control_requested: str = ""  # in LOITER: why the backseat asked for control ("": it has not)
    _events: list[FrontseatEvent] = field(default_factory=list)

    def _enter(self, mode: Mode, t: float, reason: str, kind: str = "mode_change",
               **extra: float) -> None:
        """Change mode (a request for control does not outlive the mode it was made in)."""
        previous = self.mode
        if mode is previous:
            return
        self.mode, self.mode_since_s = mode, t
        self.control_requested = ""
        self._entered(mode)
        self.timeline.append(TimelineEntry(t=round(t, 3), mode=mode, reason=reason))
        self._events.append(FrontseatEvent(t_s=t, kind=kind, mode=mode, previous_mode=previous,
                                           reason=reason, **extra))

    def _entered(self, mode: Mode) -> None:
        """What a frontseat of its own does on entering a mode."""

    def _event(self, kind: str, t: float, reason: str) -> None:
        self._events.append(FrontseatEvent(t_s=t, kind=kind, mode=self.mode, reason=reason))

    def take_events(self) -> list[FrontseatEvent]:
        events, self._events = self._events, []
        return events
