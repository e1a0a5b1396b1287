"""Perception skills for repac: ``detect_bricks`` and ``find_missing_parts``."""

from .catalogue import LEGO, BrickType, Catalogue, load_catalogue
from .detector import BrickDetector, Detection, DetectionResult
from .skills import DetectBricks, FindMissingParts, missing_parts, write_detections

__all__ = ["LEGO", "BrickDetector", "BrickType", "Catalogue", "DetectBricks", "Detection", "DetectionResult",
           "FindMissingParts", "load_catalogue", "missing_parts", "write_detections"]
