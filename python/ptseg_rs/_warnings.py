"""The warnings ptseg_rs gives (UserWarning subclasses, so they can be
filtered by class)."""

from __future__ import annotations

__all__ = ["PtsegWarning", "SensorHeightWarning", "WholeSweepWarning"]


class PtsegWarning(UserWarning):
    """Base class of the warnings ptseg_rs gives."""


class WholeSweepWarning(PtsegWarning):
    """`segment` was given a cloud that holds ground: a whole sweep, which
    `segment_scan` segments (ground and walls would become one segment)."""


class SensorHeightWarning(PtsegWarning):
    """`segment_scan` estimated the sensor height, and the estimate is
    unreliable (pass ``sensor_height=``)."""
