import numpy as np
import pytest

from dfiglab import PAPER_CASE, with_overrides


@pytest.fixture
def paper():
    return PAPER_CASE


@pytest.fixture
def kp257():
    return with_overrides(PAPER_CASE, {"pll.kp_pu": 2.57})


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)
