"""The package's own exception types.

Every error a user can cause (a bad file, a bad value, an impossible request) is raised as
one of these with a message that names the file, field or value at fault.
"""


class FusionNavError(Exception):
    """Base class of every fusion_nav error."""


class ConfigError(FusionNavError, ValueError):
    """A configuration value is missing, of the wrong type or out of range."""


class MapError(FusionNavError):
    """A map file (YAML or image) is missing, malformed or unreadable."""


class PlanningError(FusionNavError):
    """Global planning failed."""


class InvalidEndpointError(PlanningError, ValueError):
    """Start or goal is not usable: NaN/inf, outside the map, or blocked beyond tolerance."""


class NoPathError(PlanningError):
    """Start and goal are valid but no collision-free path connects them."""


class RecordingError(FusionNavError):
    """A recording (rosbag2) or live-view output cannot be used: the path exists or is not
    writable, the port is taken."""
