"""What a scorer reads about a neighbor besides the path objects: the object categories of
its farsight view."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def farsight_categories(view: dict | None, lut: np.ndarray, categories: Sequence[str], min_share: float) -> list[str]:
    """Map categories covering at least ``min_share`` of the farsight view's pixels, in
    category order; [] without a view. ``view["semantic"]``: (H, W) label ids; ``lut``: label id
    -> category index or -1 (:func:`voronav.mapping.config.category_lookup`)."""
    if view is None:
        return []
    labels = lut[np.asarray(view["semantic"])]
    counts = np.bincount(labels[labels >= 0].ravel(), minlength=len(categories))
    return [categories[k] for k in np.flatnonzero(counts / max(labels.size, 1) >= min_share)]
