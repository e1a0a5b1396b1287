"""Perception skills for repac: ``detect_bricks`` and ``find_missing_parts``.

The detector (numpy, scipy) is imported on first use of its names, so that registering
the plugin at every ``repac`` start stays cheap.
"""

from __future__ import annotations

from typing import Any

from .catalogue import LEGO, BrickType, Catalogue, load_catalogue
from .skills import DetectBricks, FindMissingParts, missing_parts, write_detections

_FROM_DETECTOR = {"BrickDetector", "Detection", "DetectionResult"}

__all__ = ["LEGO", "BrickDetector", "BrickType", "Catalogue", "DetectBricks", "Detection", "DetectionResult",
           "FindMissingParts", "load_catalogue", "missing_parts", "write_detections"]


def __getattr__(name: str) -> Any:
    if name in _FROM_DETECTOR:
        from . import detector

        return getattr(detector, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
