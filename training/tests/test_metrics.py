"""Python metrics equal the core's (src/metrics.rs) on fixtures written by the Rust test
`tests/metrics_fixtures.rs` (scripts/test-all.sh writes them before pytest runs; without them
this test runs that Rust test itself)."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from radar_ogm_train.metrics import frame_metrics, frame_first_returns, hard_render, summarise

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def fixtures(tmp_path_factory):
    d = os.environ.get("RADAR_OGM_METRICS_FIXTURES")
    if d and (Path(d) / "metrics_fixtures.json").exists():
        return json.loads((Path(d) / "metrics_fixtures.json").read_text())
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.fail("no metrics fixtures (RADAR_OGM_METRICS_FIXTURES) and no cargo to write them")
    out = tmp_path_factory.mktemp("fixtures")
    env = dict(os.environ, RADAR_OGM_METRICS_FIXTURES=str(out))
    subprocess.run([cargo, "test", "-q", "-p", "radar-ogm", "--test", "metrics_fixtures"], cwd=ROOT, env=env,
                   check=True)
    return json.loads((out / "metrics_fixtures.json").read_text())


def test_python_metrics_equal_the_cores(fixtures):
    mask = np.array(fixtures["mask"], dtype=bool)
    dr = fixtures["range_bin_m"]
    frames = []
    assert len(fixtures["frames"]) >= 10
    for rec in fixtures["frames"]:
        p = np.array(rec["pred_first_return"])
        t = np.array(rec["target_first_return"])
        if rec["pred_grid"] is None:
            m = frame_first_returns(p, t, mask, dr)
        else:
            m = frame_metrics(np.array(rec["pred_grid"], dtype=np.int8), p, t, mask, dr)
        want = rec["metrics"]
        for k in ("free_free", "free_unfree", "unfree_free", "unfree_unfree", "free_absent", "unfree_absent"):
            assert getattr(m, k) == want[k], k
        for k in ("iou_free", "iou_unfree", "miou", "mae_m"):
            assert getattr(m, k) == pytest.approx(want[k], rel=1e-12, abs=1e-12), k
        frames.append(m)
    s = summarise(frames)
    for k, v in fixtures["summary"].items():
        assert s[k] == pytest.approx(v, rel=1e-12, abs=1e-12), k


def test_empty_union_counts_as_one():
    mask = np.ones((4, 3), bool)
    m = frame_first_returns(np.array([4, 4, 4]), np.array([4, 4, 4]), mask, 0.5)
    assert (m.iou_free, m.iou_unfree, m.unfree_absent, m.mae_m) == (1.0, 1.0, True, 0.0)
    m = frame_first_returns(np.array([1, 4, 4]), np.array([4, 4, 4]), mask, 0.5)
    assert m.iou_unfree == 0.0 and m.mae_m == pytest.approx(3 * 0.5 / 3)
    with pytest.raises(ValueError):
        frame_first_returns(np.array([4, 4, 4]), np.array([4, 4, 4]), np.zeros((4, 3), bool), 0.5)
    with pytest.raises(ValueError):
        summarise([])


def test_hard_render():
    g = hard_render(np.array([2, 0, 4]), 4)
    assert g[:, 0].tolist() == [0, 0, 1, 2] and g[:, 1].tolist() == [1, 2, 2, 2] and g[:, 2].tolist() == [0] * 4
