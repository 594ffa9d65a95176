import numpy as np
import pytest

from voronav.planning.decision import decide


def test_exploratory_untravelled_neighbor_wins_regardless_of_semantics():
    # neighbor 0: exploratory + untravelled; 1: untravelled only; 2: exploratory but travelled
    d = decide([1, 0, 1], [1, 1, 0], semantic=[0.0, 1.0, 1.0])
    assert d.choice == 0
    np.testing.assert_allclose(d.exploration, [2, 0, 2])


def test_exploration_outranks_efficiency():
    assert decide([0, 1], [1, 0], semantic=[1.0, 0.0]).choice == 1


def test_semantics_only_break_ties_on_p_plus_c():
    assert decide([1, 1, 0], [1, 1, 1], semantic=[0.2, 0.9, 1.0]).choice == 1
    assert decide([1, 1], [1, 1], semantic=[0.7, 0.3]).choice == 0


def test_ties_without_semantics_use_cost_then_index():
    assert decide([1, 1], [1, 1], tie_break=[5.0, 2.0]).choice == 1
    assert decide([1, 1], [1, 1]).choice == 0
    with pytest.raises(ValueError, match="no neighbor"):
        decide([], [])
