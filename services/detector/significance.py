"""Whether a cluster standing above the seabed is an object or seabed texture.

The rule: a cluster is a target when the median height of its soundings above their local
seabed plane exceeds both `min_target_height` and SIGNIFICANCE times the residual noise of the
seabed around it (the median of the trusted cells' robust std within two cells, measured from
the soundings), and it holds at least COUNT_SHARE of the soundings that the local sounding
density puts on a footprint of its size. The median, not the highest sounding: a bump of
seabed texture rises to a point, so only a few of its soundings stand near its top, while an
object's top is flat and most of its soundings are on it.

What it is designed for: no false target from seabed texture on seabeds up to 0.12 m rough
(a correlated field, 2 m cells) under 0.02-0.1 m range noise, while every object 1 m tall is
kept. Measured over 2.4 km2 of target-free rough seabed (bench/detection_quality.py), texture
clusters reach a median of 7.4 sigma; real objects 1 m tall stand at 10 sigma or more, and
SIGNIFICANCE = 8.5 sits between them. The count rule removes sparse clusters that chance
draws across a wide box (a few echoes that link up), which a real object's top never is.

Under a sound-speed error the swaths' smiled sheets are judged pass by pass (see passes): the
noise is what each pass scatters about its own sheet, and the height what each pass saw above
its own sheet, so that a sheet is no object and its offset no noise.
"""

from __future__ import annotations

from dataclasses import dataclass

from services.detector.targets import TargetBox

SIGNIFICANCE = 8.5
COUNT_SHARE = 0.3


@dataclass(frozen=True)
class Evidence:
    """What a cluster offers to be believed."""

    box: TargetBox
    noise_m: float  # the local seabed noise around it
    density_per_m2: float  # soundings per m^2 of the seabed around it
    min_height_m: float
    # Its median height above the seabed as each pass saw it (see passes), when a pass's
    # sheet stands off the plane there; else the box's, above the plane.
    seen_height_m: float | None = None

    @property
    def median_height_m(self) -> float:
        return self.box.median_height_m if self.seen_height_m is None else self.seen_height_m

    @property
    def threshold_m(self) -> float:
        """The median height above the seabed it must exceed."""
        return max(self.min_height_m, SIGNIFICANCE * self.noise_m)

    @property
    def expected_points(self) -> float:
        """Soundings the local density puts on its footprint."""
        return self.density_per_m2 * self.box.length_m * self.box.width_m

    def why_not(self) -> str | None:
        """None for a target; otherwise what it lacks."""
        if self.median_height_m <= self.threshold_m:
            return (f"median height {self.median_height_m:.2f} m is not above "
                    f"{self.threshold_m:.2f} m (noise {self.noise_m:.3f} m)")
        if self.box.points < COUNT_SHARE * self.expected_points:
            return (f"{self.box.points} soundings where a real object of its size would give "
                    f"{self.expected_points:.0f}")
        return None


def judge(e: Evidence) -> bool:
    return e.why_not() is None
