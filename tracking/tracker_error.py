"""The one exception of a tracker that failed for good, whatever the device.

It lives apart from :mod:`arreg.tracking.tracker_port` (which re-exports it) so that the
drivers can raise it while ``tracker_port.open_tracker`` imports the drivers.
"""
from __future__ import annotations


class TrackerError(RuntimeError):
    """A tracker failed in a way its driver could not recover from (one line, for the user)."""
