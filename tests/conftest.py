import numpy as np
import pytest

from fxsmc import TwoLinkArm


@pytest.fixture
def arm():
    return TwoLinkArm.paper_true()


@pytest.fixture
def nominal():
    return TwoLinkArm.paper_nominal()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
