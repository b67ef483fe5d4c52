import json

import numpy as np

from radar_ogm_train.check_dataset import dataset_problems, main


def write_scene(root, n, frames, labels_rows=None, cube_rows=None):
    d = root / f"scene_{n}"
    d.mkdir(parents=True)
    (d / "scene.json").write_text(json.dumps({"frames": frames}))
    np.save(d / "cubes.npy", np.zeros((frames if cube_rows is None else cube_rows, 2, 2, 2), np.float32))
    np.save(d / "first_return.npy", np.zeros((frames if labels_rows is None else labels_rows, 3), np.int32))
    return d


def test_a_complete_dataset_has_no_problem(tmp_path):
    for n in (1, 2):
        write_scene(tmp_path, n, 4)
    assert dataset_problems(tmp_path, 2, 4) == []
    assert main([str(tmp_path), "--scenes", "2", "--frames", "4"]) == 0


def test_another_frame_count_is_named_per_scene(tmp_path):
    write_scene(tmp_path, 1, 4)
    write_scene(tmp_path, 2, 8)
    problems = dataset_problems(tmp_path, 2, 4)
    assert len(problems) == 3, problems
    assert all("scene_2" in p and "8 frames, expected 4" in p for p in problems)
    assert main([str(tmp_path), "--scenes", "2", "--frames", "4"]) == 1


def test_missing_and_interrupted_scenes_are_problems(tmp_path, capsys):
    write_scene(tmp_path, 1, 4)
    (write_scene(tmp_path, 2, 4) / "first_return.npy").unlink()  # interrupted before its labels
    write_scene(tmp_path, 3, 4, cube_rows=3)  # cubes cut short
    problems = dataset_problems(tmp_path, 4, 4)
    assert any("scene_2/first_return.npy: missing" in p for p in problems)
    assert any("scene_3/cubes.npy: 3 frames, expected 4" in p for p in problems)
    assert any("scene_4/scene.json: missing" in p for p in problems)
    assert len(problems) == 3, problems
    assert main([str(tmp_path), "--scenes", "4", "--frames", "4"]) == 1
    assert "scene_4/scene.json: missing" in capsys.readouterr().err


def test_unreadable_files_are_problems_not_crashes(tmp_path):
    d = write_scene(tmp_path, 1, 4)
    (d / "scene.json").write_text("{not json")
    (d / "cubes.npy").write_bytes(b"garbage")
    problems = dataset_problems(tmp_path, 1, 4)
    assert len(problems) == 1 and "scene.json: unreadable" in problems[0], problems
    (d / "scene.json").write_text(json.dumps({"frames": 4}))
    problems = dataset_problems(tmp_path, 1, 4)
    assert len(problems) == 1 and "cubes.npy: unreadable" in problems[0], problems


def test_only_checks_the_named_scenes(tmp_path):
    # A `simulate --only 1,3` folder: scenes 1 and 3, no scene 2.
    write_scene(tmp_path, 1, 4)
    write_scene(tmp_path, 3, 4)
    assert dataset_problems(tmp_path, 3, 4, only=[1, 3]) == []
    assert any("scene_2/scene.json: missing" in p for p in dataset_problems(tmp_path, 3, 4))
    assert main([str(tmp_path), "--scenes", "3", "--frames", "4", "--only", "1,3"]) == 0
    assert main([str(tmp_path), "--scenes", "3", "--frames", "4", "--only", "1,2"]) == 1
