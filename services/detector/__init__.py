"""The detector: targets standing above the seabed and coverage gaps in a survey's soundings.

`detect` is the pure algorithm (design 4.5); the service module wires it to the bus.
"""

from services.detector.detect import DetectResult, detect

__all__ = ["DetectResult", "detect"]
