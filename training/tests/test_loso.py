import json
import math

import numpy as np
import pytest

from radar_ogm_train.data import write_synthetic_scene
from radar_ogm_train.geometry import Geometry
from radar_ogm_train.loso import THESIS, LosoError, main, markdown, parse_folds, read_baselines, table


def fake_fold(out, k, mae):
    d = out / f"f{k}"
    d.mkdir(parents=True)
    rows = {name: {"mae_m": mae + off, "miou": 0.5 + 0.01 * k} for name, off in
            (("model", 0.0), ("shuffled_input", 10.0), ("prior", 5.0))}
    (d / "eval.json").write_text(json.dumps({"split": {"train": [], "val": [], "test": [k + 1]}, "rows": rows}))


def test_table_gives_rows_and_the_macro_mean_and_std(tmp_path):
    maes = [7.0, 5.0, 3.0]
    for k, m in zip((0, 2, 4), maes):
        fake_fold(tmp_path, k, m)
    b = tmp_path / "b.json"
    b.write_text(json.dumps([{"scene": s, "no_hit_share": 0.1 * s, "methods": [
        {"method": "prior-loso", "mae_m": 20.0 + s, "miou": 0.4}, {"method": "cfar-ism", "mae_m": 15.0, "miou": 0.5}]}
        for s in (1, 3, 5)]))
    t = table(tmp_path, [0, 2, 4], read_baselines(b))
    assert [r["scene"] for r in t["rows"]] == [1, 3, 5]
    assert t["rows"][1]["cfar-ism"]["mae_m"] == 15.0 and t["rows"][2]["prior-loso"]["mae_m"] == 25.0
    mean = sum(maes) / 3
    assert math.isclose(t["macro"]["model"]["mae_m"]["mean"], mean)
    assert math.isclose(t["macro"]["model"]["mae_m"]["std"], math.sqrt(sum((m - mean) ** 2 for m in maes) / 3))
    assert math.isclose(t["macro"]["shuffled_input"]["mae_m"]["mean"], mean + 10.0)
    md = markdown(t)
    assert "| 3 | 30.0 % | 5.00 / 0.520 |" in md and "macro mean ± std" in md


def test_the_thesis_macro_row_is_its_table():
    xs = [THESIS[s][0] for s in range(1, 8)]
    mean = sum(xs) / 7
    assert round(mean, 2) == 5.75  # thesis Table 4.2: 5.75 ± 1.07
    assert round(math.sqrt(sum((x - mean) ** 2 for x in xs) / 7), 2) == 1.07


def test_unreadable_results_are_named(tmp_path):
    (tmp_path / "f0").mkdir()
    (tmp_path / "f0" / "eval.json").write_text("{}")
    with pytest.raises(LosoError, match="f0/eval.json"):
        table(tmp_path, [0], {})
    bad = tmp_path / "b.json"
    bad.write_text('[{"scene": 1}]')
    with pytest.raises(LosoError, match="b.json"):
        read_baselines(bad)
    assert parse_folds("3,0") == [0, 3]
    with pytest.raises(Exception, match="folds"):
        parse_folds("7")


def test_one_real_fold_trains_scores_and_resumes_nothing(tmp_path):
    g = Geometry.tiny(16, 8, 16)
    data = tmp_path / "data"
    for n in range(1, 8):
        write_synthetic_scene(data / f"scene_{n}", g, 6, seed=n, number=n, dtype=np.float32)
    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps({"name": "t", "model": {"kind": "first_return", "encoder": "doppler_max", "widths": [4, 8]},
                               "batch_size": 2, "epochs": 1, "steps_per_epoch": 2, "threads": 1}))
    out = tmp_path / "loso"
    assert main(["--config", str(cfg), "--data", str(data), "--out", str(out), "--folds", "2"]) == 0
    ev = json.loads((out / "f2" / "eval.json").read_text())
    assert ev["split"]["test"] == [3] and sorted(ev["split"]["train"]) == [1, 2, 5, 6, 7]  # validation: scene 4
    t = json.loads((out / "loso.json").read_text())
    assert [r["scene"] for r in t["rows"]] == [3] and "model" in t["macro"]
    stamp = (out / "f2" / "eval.json").stat().st_mtime_ns
    assert main(["--config", str(cfg), "--data", str(data), "--out", str(out), "--folds", "2"]) == 0
    assert (out / "f2" / "eval.json").stat().st_mtime_ns == stamp  # a finished fold is not rerun
    with pytest.raises(SystemExit):
        main(["--config", str(cfg), "--data", str(tmp_path / "nothing"), "--out", str(out)])
