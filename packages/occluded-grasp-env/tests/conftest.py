from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import gymnasium
import pytest
from env_helpers import make


@pytest.fixture
def ground_env() -> Iterator[gymnasium.Env[Any, Any]]:
    env = make(joint_noise=0.0)
    yield env
    env.close()
