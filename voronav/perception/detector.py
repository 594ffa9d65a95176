"""Detectors turn an observation into a per-pixel map-category label image.

A detector answers, for each pixel, which of the map's K categories it shows (-1 for
none). The semantic map only sees this label image, so a learned detector (Grounded-SAM)
and the simulator's ground truth are interchangeable.
"""

from __future__ import annotations

from typing import Protocol, Sequence

import numpy as np

from voronav.mapping.config import category_lookup


class Detector(Protocol):
    def labels(self, observation: dict) -> np.ndarray:
        """(H, W) int32 map-category index per pixel, -1 where no category is seen."""


class GroundTruthDetector:
    """Reads the simulator's semantic frame: exact masks, the paper's ground-truth-semantics setting
    (appendix B.3)."""

    def __init__(self, label_names: Sequence[str], categories: Sequence[str]):
        self._lut = category_lookup(label_names, categories)

    def labels(self, observation: dict) -> np.ndarray:
        return self._lut[observation["semantic"]]
