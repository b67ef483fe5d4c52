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
                                "reproduce": "scripts/train-model.sh m"}
    assert back["test_controls"]["shuffled_input"]["mae_m"] == 20.0
    assert "loss" not in back["test_controls"]["model"]
    assert back["file"] == "m.onnx"
