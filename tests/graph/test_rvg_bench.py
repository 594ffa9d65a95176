"""The RVG benchmark entry point runs on the synthetic house and on a given map (no timing asserted)."""

from __future__ import annotations

import pytest

from voronav.graph.bench import median_rvg_ms
from voronav.graph.config import RVGConfig
from voronav.graph.synthetic import FREE, house_map, paint_map


def test_median_rvg_ms_returns_milliseconds():
    assert median_rvg_ms(repeats=1) > 0
    occ = paint_map((40, 40), [(5, 5, 35, 35)])
    assert median_rvg_ms(repeats=1, occupancy=occ, agent_rc=(20, 20), config=RVGConfig(cell_m=0.1)) > 0
    with pytest.raises(ValueError, match="agent_rc"):
        median_rvg_ms(repeats=1, occupancy=occ)


def test_house_map_is_a_ten_metre_house_with_the_agent_in_free_space():
    occ, (row, col) = house_map(seed=4)
    assert occ.shape == (480, 480) and occ[row, col] == FREE
    rows = (occ != 0).any(axis=1).nonzero()[0]
    assert 195 <= rows[-1] - rows[0] + 1 <= 205  # 10 m at 5 cm
