"""What a scorer reads about a neighbor besides the path objects: the object categories of
its farsight view, and whether the evidence shows the target itself."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from voronav.planning.scoring import NeighborContext


def farsight_categories(view: dict | None, lut: np.ndarray, categories: Sequence[str], min_share: float) -> list[str]:
    """Map categories covering at least ``min_share`` of the farsight view's pixels, in
    category order; [] without a view. ``view["semantic"]``: (H, W) label ids; ``lut``: label id
    -> category index or -1 (:func:`voronav.mapping.config.category_lookup`)."""
    if view is None:
        return []
    labels = lut[np.asarray(view["semantic"])]
    counts = np.bincount(labels[labels >= 0].ravel(), minlength=len(categories))
    return [categories[k] for k in np.flatnonzero(counts / max(labels.size, 1) >= min_share)]


def shows_target(neighbor: NeighborContext, target: str, lut: np.ndarray, categories: Sequence[str], min_share: float,
                 use_path: bool = True, use_farsight: bool = True) -> bool:
    """Whether ``neighbor``'s evidence shows ``target`` (a map category name) itself: an object
    of that category along its exploratory paths, or the category covering at least
    ``min_share`` of its farsight view's pixels (``lut``, ``categories`` as for
    :func:`farsight_categories`; a view without a ``semantic`` label image, e.g. one only
    captioned from RGB, shows nothing here). A target seen only in the distance, too far for
    the depth range, is in the view but not on the map."""
    if use_path and any(o.category == target for path in neighbor.paths_objects for o in path):
        return True
    view = neighbor.farsight
    if not (use_farsight and view is not None and "semantic" in view and target in categories):
        return False
    # The one category's pixels, as farsight_categories counts them, without the gather and
    # histogram over every category (a fifth of the time on a 640x480 view).
    labels = np.asarray(view["semantic"])
    ids = np.flatnonzero(lut == list(categories).index(target))
    return np.count_nonzero(np.isin(labels, ids)) / max(labels.size, 1) >= min_share
