import os
import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
torch.set_num_threads(1)
os.environ.setdefault("OMP_NUM_THREADS", "1")

from radar_ogm_train.geometry import Geometry  # noqa: E402


@pytest.fixture
def tiny():
    """R = 16, D = 8, A = 16, one excluded sector; mirror partners for 15 of 16 columns."""
    return Geometry.tiny(16, 8, 16)


@pytest.fixture
def tiny2():
    """A second, non-square geometry with network padding (R = 12, D = 16, A = 10)."""
    g = Geometry.tiny(12, 16, 10, name="tiny2")
    g.pad_range_far = 2
    g.pad_azimuth_each_side = 1
    return g
