"""harstream: Human Activity Regions from robot recordings, logged to Rerun by bag time."""

__version__ = "0.1.0"

__all__ = ["__version__"]
