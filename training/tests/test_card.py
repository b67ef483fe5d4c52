import json

from radar_ogm_train.card import complete


def test_card_gains_dataset_command_reproduce_and_controls(tmp_path):
    card = tmp_path / "m.card.json"
    card.write_text(json.dumps({"file": "m.onnx", "training": {"seed": 0}}))
    ev = tmp_path / "m.eval.json"
    row = {"iou_free": 0.7, "iou_unfree": 0.6, "miou": 0.65, "mae_m": 7.0, "mae_var_m2": 1.0, "frames": 5, "loss": 3.0}
    ev.write_text(json.dumps({"evaluated": "test", "split": {"test": [6]},
                              "rows": {"model": row, "shuffled_input": {**row, "mae_m": 20.0}, "prior": row}}))
    out = complete(card, ev, "radar-ogm simulate --seed 0", "scripts/train-model.sh m")
    back = json.loads(card.read_text())
    assert back == out
    assert back["training"] == {"seed": 0, "dataset_command": "radar-ogm simulate --seed 0",
                                "reproduce": "scripts/train-model.sh m", "total_train_time_s": 0.0}
    assert back["test_controls"]["shuffled_input"]["mae_m"] == 20.0
    assert "loss" not in back["test_controls"]["model"]
    assert back["file"] == "m.onnx"


def test_card_sums_the_training_time_of_previous_stages(tmp_path):
    row = {"iou_free": 0.7, "iou_unfree": 0.6, "miou": 0.65, "mae_m": 7.0, "mae_var_m2": 1.0, "frames": 5}
    ev = tmp_path / "e.json"
    ev.write_text(json.dumps({"evaluated": "test", "rows": {"model": row}}))
    first = tmp_path / "a.card.json"
    first.write_text(json.dumps({"training": {"train_time_s": 100.0}}))
    complete(first, ev, "sim", "train a")
    second = tmp_path / "b.card.json"
    second.write_text(json.dumps({"training": {"train_time_s": 50.0}}))
    complete(second, ev, "sim", "train b", [first])
    third = tmp_path / "c.card.json"
    third.write_text(json.dumps({"training": {"train_time_s": 7.0}}))
    out = complete(third, ev, "sim", "train c", [second])
    assert out["training"]["total_train_time_s"] == 157.0, "the chain a → b → c"
    assert out["training"]["previous_stages"] == [{"card": "b.card.json", "reproduce": "train b",
                                                   "total_train_time_s": 150.0}]
    broken = tmp_path / "broken.card.json"
    broken.write_text("{")
    import pytest
    with pytest.raises(SystemExit, match="broken.card.json"):
        complete(third, ev, "sim", "train c", [broken])


def test_retest_replaces_the_test_metrics_and_says_why(tmp_path):
    train_row = {"miou": 0.8, "mae_m": 5.0, "frames": 5, "loss": 0.1}
    new_row = {"iou_free": 0.7, "iou_unfree": 0.6, "miou": 0.65, "mae_m": 7.0, "mae_var_m2": 1.0, "frames": 5}
    ev = tmp_path / "e.json"
    ev.write_text(json.dumps({"onnx": "models/m.onnx", "evaluated": "test", "rows": {"model": new_row}}))
    card = tmp_path / "m.card.json"
    card.write_text(json.dumps({"training": {"train_time_s": 1.0}, "metrics": {"val": {"mae_m": 6.0}, "test": train_row}}))
    kept = complete(card, ev, "sim", "train m")
    assert kept["metrics"]["test"] == train_row and "test_note" not in kept["metrics"], "no retest: as trained"
    out = complete(card, ev, "sim", "train m", retest="scene 6 changed")
    assert out["metrics"]["test"] == new_row and out["metrics"]["val"] == {"mae_m": 6.0}
    assert out["metrics"]["test_note"].startswith("scene 6 changed") and "models/m.onnx" in out["metrics"]["test_note"]
    assert json.loads(card.read_text()) == out


def test_card_sums_a_checkpoint_stage_and_its_init_from_chain(tmp_path):
    """A previous stage given as a checkpoint (a stage not shipped by itself, e.g. an ensemble
    member): its own training time and that of every `init_from` checkpoint before it."""
    import pytest
    import torch

    row = {"iou_free": 0.7, "iou_unfree": 0.6, "miou": 0.65, "mae_m": 7.0, "mae_var_m2": 1.0, "frames": 5}
    ev = tmp_path / "e.json"
    ev.write_text(json.dumps({"evaluated": "test", "rows": {"model": row}}))
    a, b = tmp_path / "a.pt", tmp_path / "b.pt"
    torch.save({"config": {"name": "dmax", "seed": 0}, "model": {}, "elapsed": 1400.0, "epoch": 25}, a)
    torch.save({"config": {"name": "cube", "seed": 0, "init_from": str(a)}, "model": {}, "elapsed": 200.0,
                "epoch": 2}, b)
    card = tmp_path / "t.card.json"
    card.write_text(json.dumps({"training": {"train_time_s": 300.0}}))
    out = complete(card, ev, "sim", "train t", [b])
    assert out["training"]["total_train_time_s"] == 1900.0
    assert [s["config"] for s in out["training"]["previous_stages"]] == ["dmax", "cube"]
    (tmp_path / "junk.pt").write_text("not a checkpoint")
    with pytest.raises(SystemExit, match="junk.pt"):
        complete(card, ev, "sim", "train t", [tmp_path / "junk.pt"])
