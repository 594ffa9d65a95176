import math

import pytest

from voronav.eval.metrics import failure_class, sca, sea, spl


def test_spl_by_hand():
    assert spl(True, 4.0, 5.0) == pytest.approx(0.8)
    assert spl(True, 4.0, 3.9) == 1.0  # a path shorter than the geodesic (discretisation) caps at 1
    assert spl(False, 4.0, 4.0) == 0.0


def test_sca_by_hand():
    assert sca(True, 3, 30, eta=0.1) == pytest.approx(0.99)
    assert sca(True, 3, 30, eta=1.0) == pytest.approx(0.9)
    assert sca(True, 0, 0, eta=1.0) == 1.0
    assert sca(False, 0, 10, eta=0.1) == 0.0


def test_sea_by_hand():
    # 36 m^2 = 360000 cm^2, sqrt = 600; over 12 m of path
    assert sea(True, 36.0, 12.0, gamma=1.0) == pytest.approx(50.0)
    assert sea(True, 36.0, 12.0, gamma=0.002) == pytest.approx(0.1)
    assert sea(True, 36.0, 0.0, gamma=1.0) == 0.0
    assert sea(False, 36.0, 12.0, gamma=1.0) == 0.0


def test_failure_classes():
    assert failure_class(True, True, True) == ""
    assert failure_class(False, True, True) == "planning"
    assert failure_class(False, False, True) == "detection"
    assert failure_class(False, False, False) == "exploration"
    assert not math.isnan(spl(True, 0.0, 0.0))
