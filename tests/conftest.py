import numpy as np
import pytest

import ditsmc


@pytest.fixture(scope="session")
def arm() -> ditsmc.TwoLinkArm:
    return ditsmc.TwoLinkArm()


@pytest.fixture(scope="session")
def model(arm):
    return ditsmc.discretize(arm, 0.01)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
