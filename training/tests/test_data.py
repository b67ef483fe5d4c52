import json

import numpy as np
import pytest

from radar_ogm_train.data import (DatasetError, FrameDataset, Scene, doppler_flip_index, find_scenes, loso_splits,
                                  mirror_frame, protocol_split, shift_frame, write_synthetic_scene)
from radar_ogm_train.geometry import Geometry


def test_splits():
    assert protocol_split() == {"train": [1, 3, 4, 5, 7], "val": [2], "test": [6]}
    folds = loso_splits()
    assert [f["test"][0] for f in folds] == [1, 2, 3, 4, 5, 6, 7]
    for f in folds:
        scenes = f["train"] + f["val"] + f["test"]
        assert sorted(scenes) == list(range(1, 8)) and len(f["train"]) == 5


@pytest.mark.parametrize("dtype", [np.float32, np.float16])
def test_scene_folder_round_trip(tmp_path, tiny, dtype):
    p = write_synthetic_scene(tmp_path / "scene_3", tiny, 5, seed=1, dtype=dtype, number=3)
    s = Scene(p)
    assert s.number == 3 and s.frames == 5 and isinstance(s.cubes, np.memmap)
    raw = np.load(p / "cubes.npy")
    assert np.array_equal(s.cube(2), raw[2].astype(np.float32).transpose(1, 0, 2))
    ds = FrameDataset([s], history=3)
    assert len(ds) == 3  # t = 2, 3, 4
    item = ds[0]
    assert item["cube"].shape == (3, tiny.doppler_bins, tiny.range_bins, tiny.azimuth_bins)
    assert item["t"] == 2 and item["first_return"].shape == (tiny.azimuth_bins,)
    assert find_scenes(tmp_path) == {3: p}


def test_drives_linked_under_other_numbers_keep_their_folder_number(tmp_path, tiny):
    # Seed 1's `scene_1` (provenance scene_number 1) linked into a dataset as `scene_11`
    # must be a scene of its own, not overwrite scene 1 (which silently halved the data).
    a = write_synthetic_scene(tmp_path / "run0" / "scene_1", tiny, 4, seed=1, number=1)
    b = write_synthetic_scene(tmp_path / "run1" / "scene_1", tiny, 6, seed=2, number=1)
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    (mixed / "scene_1").symlink_to(a, target_is_directory=True)
    (mixed / "scene_11").symlink_to(b, target_is_directory=True)
    found = find_scenes(mixed)
    assert sorted(found) == [1, 11]
    scenes = [Scene(found[1]), Scene(found[11])]
    assert [s.number for s in scenes] == [1, 11]
    ds = FrameDataset(scenes)
    assert sorted(ds.scenes) == [1, 11] and len(ds) == 10
    assert sorted({ds[i]["scene"] for i in range(len(ds))}) == [1, 11]
    # Two folders that do resolve to one number are refused, naming both.
    other = write_synthetic_scene(tmp_path / "run2" / "s", tiny, 3, seed=3, number=1)
    with pytest.raises(DatasetError, match="both have scene number 1"):
        FrameDataset([Scene(a), Scene(other)])


def test_bad_folders_are_named_errors(tmp_path, tiny):
    p = write_synthetic_scene(tmp_path / "scene_1", tiny, 3)
    np.save(p / "first_return.npy", np.full((3, tiny.azimuth_bins), tiny.range_bins + 1, np.int16))
    with pytest.raises(DatasetError, match="first_return.npy"):
        Scene(p)
    np.save(p / "first_return.npy", np.zeros((2, tiny.azimuth_bins), np.int16))
    with pytest.raises(DatasetError, match="first_return.npy"):
        Scene(p)
    np.save(p / "first_return.npy", np.zeros((3, tiny.azimuth_bins), np.int16))
    np.save(p / "cubes.npy", np.zeros((3, 2, 2, 2), np.float32))
    with pytest.raises(DatasetError, match="cubes.npy"):
        Scene(p)
    meta = json.loads((p / "scene.json").read_text())
    del meta["geometry"]["range_bins"]
    (p / "scene.json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match="range_bins"):
        Scene(p)
    with pytest.raises(DatasetError, match="scene.json"):
        Scene(tmp_path / "nothing")


def test_mirror_is_exact_on_the_grid(tiny):
    partner = tiny.mirror_columns()
    sines = tiny.azimuth_sines()
    ok = partner >= 0
    assert np.allclose(sines[partner[ok]], -sines[ok])
    assert ok.sum() == tiny.azimuth_bins - 1  # A = N − 2o − 1: one column has no partner
    rng = np.random.default_rng(0)
    cube = rng.random((tiny.doppler_bins, tiny.range_bins, tiny.azimuth_bins)).astype(np.float32)
    fr = rng.integers(0, tiny.range_bins + 1, tiny.azimuth_bins)
    mask = tiny.valid_mask()
    c, f, m = mirror_frame(cube, fr, mask, partner)
    for i in range(tiny.azimuth_bins):
        if partner[i] >= 0:
            assert np.array_equal(c[..., i], cube[..., partner[i]]) and f[i] == fr[partner[i]]
            assert np.array_equal(m[:, i], mask[:, partner[i]])
        else:
            assert not m[:, i].any()
    c2, f2, m2 = mirror_frame(c, f, m, partner)  # mirroring twice restores every kept column
    keep = m2.any(0)
    assert np.array_equal(c2[..., keep], cube[..., keep]) and np.array_equal(f2[keep], fr[keep])


@pytest.mark.parametrize("d", [8, 9, 32, 128])
def test_doppler_flip_maps_each_velocity_to_its_negative(d):
    g = Geometry.tiny(4, d, 4)
    v = g.doppler_velocities()
    idx = doppler_flip_index(d)
    assert sorted(idx) == list(range(d))  # a permutation: no bin lost or doubled
    assert np.array_equal(idx[idx], np.arange(d))  # an involution
    amb = d * g.doppler_bin_mps  # velocities one ambiguity apart are the same bin
    wrapped = (-v[idx] - v + amb / 2) % amb - amb / 2
    assert np.allclose(wrapped, 0.0, atol=1e-9)


def test_doppler_augmentations_move_only_the_doppler_axis(tmp_path, tiny):
    p = write_synthetic_scene(tmp_path / "scene_1", tiny, 6, seed=3)
    plain = FrameDataset([Scene(p)])
    flip = FrameDataset([Scene(p)], doppler_flip_p=1.0)
    roll = FrameDataset([Scene(p)], doppler_roll=True, seed=5)
    hist = FrameDataset([Scene(p)], history=2, doppler_roll=True, seed=5)
    idx = doppler_flip_index(tiny.doppler_bins)
    shifts = set()
    for i in range(len(plain)):
        a, b, c = plain[i], flip[i], roll[i]
        for other in (b, c):  # labels and mask are geometric: untouched
            assert np.array_equal(other["first_return"], a["first_return"])
            assert np.array_equal(other["mask"], a["mask"])
        assert np.array_equal(b["cube"].numpy(), a["cube"].numpy()[idx])
        cube, rolled = a["cube"].numpy(), c["cube"].numpy()
        k = [s for s in range(tiny.doppler_bins) if np.array_equal(np.roll(cube, s, axis=0), rolled)]
        assert len(k) >= 1  # one shift for every cell of the frame
        shifts.add(k[0])
    assert len(shifts) > 1  # the shift is drawn per sample
    h = hist[0]["cube"].numpy()  # (2, D, R, A): both history frames take the same shift
    k0 = [s for s in range(tiny.doppler_bins) if np.array_equal(np.roll(plain[0]["cube"].numpy(), s, axis=0), h[0])]
    k1 = [s for s in range(tiny.doppler_bins) if np.array_equal(np.roll(plain[1]["cube"].numpy(), s, axis=0), h[1])]
    assert k0 and k1 and set(k0) & set(k1)
    with pytest.raises(DatasetError, match="doppler_flip_p"):
        FrameDataset([Scene(p)], doppler_flip_p=1.5)


@pytest.mark.parametrize("k", [-3, -1, 1, 2])
def test_azimuth_shift_moves_cube_label_and_mask_together(tiny, k):
    rng = np.random.default_rng(1)
    a = tiny.azimuth_bins
    cube = rng.random((2, tiny.doppler_bins, tiny.range_bins, a)).astype(np.float32)
    fr = rng.integers(0, tiny.range_bins + 1, a)
    mask = tiny.valid_mask()
    c, f, m = shift_frame(cube, fr, mask, k)
    for i in range(a):
        j = i - k
        if 0 <= j < a:
            assert np.array_equal(c[..., i], cube[..., j]) and f[i] == fr[j]
            assert np.array_equal(m[:, i], mask[:, j])
        else:  # shifted in from outside the grid: no radar, no supervision
            assert not c[..., i].any() and not m[:, i].any()
    assert (~m.any(0)).sum() >= abs(k)
    c0, f0, m0 = shift_frame(cube, fr, mask, 0)
    assert c0 is cube and f0 is fr and m0 is mask
    with pytest.raises(DatasetError, match="azimuth shift"):
        shift_frame(cube, fr, mask, a)


def test_azimuth_shift_augmentation_draws_per_sample(tmp_path, tiny):
    p = write_synthetic_scene(tmp_path / "scene_1", tiny, 8, seed=2)
    plain = FrameDataset([Scene(p)], mirror_p=0.0)
    shifted = FrameDataset([Scene(p)], mirror_p=0.0, azimuth_shift=2, seed=4)
    seen = set()
    for i in range(len(plain)):
        a, b = plain[i], shifted[i]
        ks = [k for k in range(-2, 3) if np.array_equal(
            shift_frame(a["cube"].numpy(), a["first_return"].numpy(), a["mask"].numpy(), k)[1],
            b["first_return"].numpy()) and np.array_equal(
            shift_frame(a["cube"].numpy(), a["first_return"].numpy(), a["mask"].numpy(), k)[0], b["cube"].numpy())]
        assert ks, f"sample {i} is not a shift of the plain one by -2..2 columns"
        seen.add(ks[0])
    assert len(seen) > 1
    for bad in (-1, 1.5, tiny.azimuth_bins):
        with pytest.raises(DatasetError, match="azimuth_shift"):
            FrameDataset([Scene(p)], azimuth_shift=bad)


def test_radelft_and_compact_style_geometries_mirror():
    g = Geometry.radelft()
    assert (g.mirror_columns() >= 0).sum() == 239


def test_to_f16_copy(tmp_path, tiny):
    from radar_ogm_train.to_f16 import convert

    write_synthetic_scene(tmp_path / "src" / "scene_1", tiny, 3, number=1)
    convert(tmp_path / "src", tmp_path / "dst")
    a, b = Scene(tmp_path / "src" / "scene_1"), Scene(tmp_path / "dst" / "scene_1")
    assert b.cubes.dtype == np.float16 and b.meta["cube_dtype"] == "f16"
    assert np.allclose(a.cube(1), b.cube(1), rtol=1e-3, atol=1e-4)
    assert np.array_equal(a.first_return, b.first_return) and np.array_equal(a.mask, b.mask)


def _to_cube_index_scene(path, number=3):
    """Turn a cubes.npy scene into a prepared-RaDelft-style one: Pow_Frame_<n>.mat + cube_index.json."""
    import scipy.io

    cubes = np.load(path / "cubes.npy")
    src = path.parent / f"Scene{number}"
    (src / "RadarCubes").mkdir(parents=True)
    frames = []
    for t, cube in enumerate(cubes):
        rel = f"RadarCubes/Pow_Frame_{t + 1}.mat"
        scipy.io.savemat(src / rel, {"radarCube": cube.astype(np.float32)}, do_compression=True)
        frames.append({"frame": t, "source_frame": t + 1, "cube": rel, "elevation": None, "doppler_fold": None})
    index = {"version": 1, "format": "radelft-mat-v7", "root": str(src.resolve()), "layout": "test", "frames": frames}
    (path / "cube_index.json").write_text(json.dumps(index))
    (path / "cubes.npy").unlink()
    return cubes, src


def test_cube_index_scene_reads_mat_cubes(tmp_path, tiny):
    p = write_synthetic_scene(tmp_path / "scene_3", tiny, 4, seed=2, number=3)
    cubes, src = _to_cube_index_scene(p)
    s = Scene(p)
    assert s.frames == 4 and len(s.cubes) == 4
    for t in range(4):
        assert np.array_equal(s.cube(t), cubes[t].transpose(1, 0, 2))
    item = FrameDataset([s], history=1)[1]
    assert np.array_equal(item["cube"].numpy(), cubes[1].transpose(1, 0, 2))
    # A v7.3 (HDF5) file, a wrong variable and a wrong shape name the file.
    (src / "RadarCubes/Pow_Frame_2.mat").write_bytes(b"MATLAB 7.3 MAT-file".ljust(512, b" ") + b"\x89HDF\r\n\x1a\n" + bytes(512))
    with pytest.raises(DatasetError, match="Pow_Frame_2.mat"):
        s.cube(1)
    import scipy.io

    scipy.io.savemat(src / "RadarCubes/Pow_Frame_3.mat", {"cube": cubes[2]}, do_compression=True)
    with pytest.raises(DatasetError, match=r"Pow_Frame_3.mat: no variable radarCube \(found \['cube'\]\)"):
        s.cube(2)
    scipy.io.savemat(src / "RadarCubes/Pow_Frame_4.mat", {"radarCube": cubes[3][:, :, :-1]}, do_compression=True)
    with pytest.raises(DatasetError, match="Pow_Frame_4.mat: radarCube has shape"):
        s.cube(3)
