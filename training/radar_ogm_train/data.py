"""Scene folders (DESIGN.md §4) as PyTorch datasets.

A scene folder holds `scene.json`, `cubes.npy` (T, R, D, A) f32 or f16 linear magnitude,
`first_return.npy` (T, A) int16 (R = no-hit) and `valid_mask.npy` (R, A) uint8. `cubes.npy` is
memory-mapped, so a dataset of thousands of frames costs no RAM until a frame is read; every
item converts its frame once to the network layout (D, R, A) f32 (DESIGN.md §2).

A prepared RaDelft scene (`radar-ogm prepare --radelft`) has `cube_index.json` instead of
`cubes.npy`: frame t's cube is `root / frames[t].cube`, a MATLAB v7 `Pow_Frame_<n>.mat` with the
single-precision variable `radarCube` of MATLAB shape (R, D, A), read with `scipy.io.loadmat`
(which returns it in the same (R, D, A) index order). `Scene.cubes` is then a lazy sequence.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
import torch
from torch.utils.data import Dataset

from .geometry import Geometry, GeometryError

#: The thesis' 7-scene protocol (§3.2.3): train 1, 3, 4, 5, 7 / validation 2 / test 6.
PROTOCOL = {"train": [1, 3, 4, 5, 7], "val": [2], "test": [6]}


class DatasetError(ValueError):
    """A scene folder that is missing a file or whose files disagree; names the file."""


def _load_npy(path: Path, mmap: bool = False) -> np.ndarray:
    if not path.exists():
        raise DatasetError(f"{path}: missing (DESIGN.md §4 scene folder file)")
    try:
        return np.load(path, mmap_mode="r" if mmap else None, allow_pickle=False)
    except (ValueError, OSError) as e:
        raise DatasetError(f"{path}: not a readable npy file: {e}") from e


class MatCubes:
    """The cubes of a `cube_index.json` scene: `cubes[t]` loads frame t's `.mat` file (R, D, A) f32."""

    def __init__(self, index_path: Path, frames: int, shape: tuple[int, int, int]):
        try:
            index = json.loads(index_path.read_text())
        except json.JSONDecodeError as e:
            raise DatasetError(f"{index_path}: invalid JSON: {e}") from e
        if index.get("format") != "radelft-mat-v7":
            raise DatasetError(f"{index_path}: format {index.get('format')!r}, expected 'radelft-mat-v7'")
        entries = index.get("frames", [])
        if len(entries) != frames or any(e.get("frame") != t for t, e in enumerate(entries)):
            raise DatasetError(f"{index_path}: {len(entries)} entries for {frames} frames, or not in frame order")
        root = Path(index["root"])
        self.paths = [root / e["cube"] for e in entries]
        self.shape = (frames, *shape)
        self.dtype = np.dtype(np.float32)
        self.ndim = 4

    def __len__(self) -> int:
        return self.shape[0]

    def __getitem__(self, t: int) -> np.ndarray:
        import scipy.io  # only prepared RaDelft scenes need scipy

        path = self.paths[t]
        try:
            data = scipy.io.loadmat(path, variable_names=["radarCube"])
        except (OSError, ValueError, NotImplementedError) as e:
            raise DatasetError(f"{path}: not a readable MATLAB v5/v7 file (v7.3 is not supported, re-save as v7): {e}") from e
        if "radarCube" not in data:
            found = sorted(name for name, _, _ in scipy.io.whosmat(path))
            raise DatasetError(f"{path}: no variable radarCube (found {found})")
        cube = np.asarray(data["radarCube"], dtype=np.float32)
        if cube.shape != self.shape[1:]:
            raise DatasetError(f"{path}: radarCube has shape {cube.shape}, expected {self.shape[1:]} (R, D, A)")
        return cube


class Scene:
    """One scene folder: geometry, memory-mapped cubes (or `.mat` cubes through `cube_index.json`),
    labels and mask, all shape-checked."""

    def __init__(self, path: str | os.PathLike, require_labels: bool = True):
        self.path = Path(path)
        meta_path = self.path / "scene.json"
        if not meta_path.exists():
            raise DatasetError(f"{meta_path}: missing (is {self.path} a scene folder?)")
        try:
            self.meta = json.loads(meta_path.read_text())
        except json.JSONDecodeError as e:
            raise DatasetError(f"{meta_path}: invalid JSON: {e}") from e
        try:
            self.geometry = Geometry.from_dict(self.meta.get("geometry", {}), where=f"{meta_path} geometry")
        except GeometryError as e:
            raise DatasetError(str(e)) from e
        self.name = str(self.meta.get("name", self.path.name))
        r, d, a = self.geometry.cube_shape()
        if not (self.path / "cubes.npy").exists() and (self.path / "cube_index.json").exists():
            self.cubes = MatCubes(self.path / "cube_index.json", int(self.meta.get("frames", 0)), (r, d, a))
        else:
            self.cubes = _load_npy(self.path / "cubes.npy", mmap=True)
        frames = int(self.meta.get("frames", self.cubes.shape[0] if self.cubes.ndim else 0))
        if self.cubes.dtype not in (np.float32, np.float16):
            raise DatasetError(f"{self.path / 'cubes.npy'}: dtype {self.cubes.dtype}, expected float32 or float16")
        if self.cubes.shape != (frames, r, d, a):
            raise DatasetError(
                f"{self.path / 'cubes.npy'}: shape {self.cubes.shape}, expected (T={frames}, R={r}, D={d}, A={a})"
            )
        self.frames = frames
        self.first_return: np.ndarray | None = None
        self.mask: np.ndarray | None = None
        if require_labels or (self.path / "first_return.npy").exists():
            fr = _load_npy(self.path / "first_return.npy")
            if fr.shape != (frames, a) or fr.dtype.kind not in "iu":
                raise DatasetError(
                    f"{self.path / 'first_return.npy'}: {fr.dtype} {fr.shape}, expected int16 (T={frames}, A={a})"
                )
            if fr.size and (fr.min() < 0 or fr.max() > r):
                raise DatasetError(
                    f"{self.path / 'first_return.npy'}: values in [{fr.min()}, {fr.max()}], expected 0..{r} (R = no-hit)"
                )
            self.first_return = fr.astype(np.int64)
            m = _load_npy(self.path / "valid_mask.npy")
            if m.shape != (r, a):
                raise DatasetError(f"{self.path / 'valid_mask.npy'}: shape {m.shape}, expected (R={r}, A={a})")
            if m.size and m.max() > 1:
                raise DatasetError(f"{self.path / 'valid_mask.npy'}: values must be 0 or 1, found {m.max()}")
            self.mask = m.astype(bool)
            if not self.mask.any():
                raise DatasetError(f"{self.path / 'valid_mask.npy'}: no valid cell")

    @property
    def number(self) -> int | None:
        """The scene number: N of a `scene_N` folder (the number `find_scenes` and the splits
        use), else `provenance.scene_number`, else the folder name's trailing digits. A dataset
        may gather drives of one preset from several simulator runs under other numbers (e.g.
        seed 1's `scene_1` linked as `scene_11`); the folder's number is the one that counts."""
        m = re.fullmatch(r"scene_(\d+)", self.path.name)
        if m:
            return int(m.group(1))
        prov = self.meta.get("provenance") or {}
        if isinstance(prov, dict) and isinstance(prov.get("scene_number"), int):
            return prov["scene_number"]
        m = re.search(r"(\d+)$", self.path.name)
        return int(m.group(1)) if m else None

    def cube(self, t: int) -> np.ndarray:
        """Frame t as (D, R, A) float32 (the network layout)."""
        return np.ascontiguousarray(np.asarray(self.cubes[t], dtype=np.float32).transpose(1, 0, 2))

    def __len__(self) -> int:
        return self.frames


def find_scenes(root: str | os.PathLike) -> dict[int, Path]:
    """`scene_N` folders under `root` by scene number."""
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"{root}: not a directory")
    out: dict[int, Path] = {}
    for p in sorted(root.iterdir()):
        m = re.fullmatch(r"scene_(\d+)", p.name)
        if m and (p / "scene.json").exists():
            out[int(m.group(1))] = p
    if not out:
        raise DatasetError(f"{root}: no scene_N folders with a scene.json")
    return out


def protocol_split() -> dict[str, list[int]]:
    """The thesis' primary split (train 1, 3, 4, 5, 7 / val 2 / test 6)."""
    return {k: list(v) for k, v in PROTOCOL.items()}


def loso_splits(scenes: Sequence[int] = (1, 2, 3, 4, 5, 6, 7)) -> list[dict[str, list[int]]]:
    """Leave-one-scene-out: each scene once the test scene; validation = the next scene
    (cyclically, in the given order); the other five train (thesis §3.2.3)."""
    scenes = list(scenes)
    if len(scenes) < 3:
        raise DatasetError(f"leave-one-scene-out needs at least 3 scenes, got {scenes}")
    folds = []
    for i, test in enumerate(scenes):
        val = scenes[(i + 1) % len(scenes)]
        folds.append({"train": [s for s in scenes if s not in (test, val)], "val": [val], "test": [test]})
    return folds


def mirror_frame(cube: np.ndarray, first_return: np.ndarray, mask: np.ndarray, partner: np.ndarray):
    """Mirror one frame in azimuth (θ → −θ), exactly on the geometry's grid.

    `partner[i]` is the column with the opposite sin θ (or −1, see
    `Geometry.mirror_columns`). Column i of the output is column `partner[i]` of the input;
    columns without a partner get a zero cube and are masked out, so every label that stays
    valid is exact. The mask is mirrored too (the excluded sector moves to the other side).
    `cube` is (..., A) in the last axis; `first_return` (A,); `mask` (R, A).
    """
    return _take_columns(cube, first_return, mask, partner)


def _take_columns(cube: np.ndarray, first_return: np.ndarray, mask: np.ndarray, src: np.ndarray):
    """Column i of the outputs is column `src[i]` of the inputs; where `src[i] < 0` (no source
    column) the cube is zero and the mask False, so that column is not supervised."""
    ok = src >= 0
    src = np.where(ok, src, 0)
    c = cube[..., src].copy()
    c[..., ~ok] = 0.0
    fr = first_return[src].copy()
    m = mask[:, src].copy()
    m[:, ~ok] = False
    return c, fr, m


def shift_frame(cube: np.ndarray, first_return: np.ndarray, mask: np.ndarray, k: int):
    """Shift one frame by `k` azimuth columns (content of column i moves to column i + k).

    The columns are uniform in sin θ, where the array's beam pattern is shift-invariant, so the
    shifted magnitude cube is that of the scene moved by k·Δ(sin θ), with the same range
    profile and azimuth spread. Cube, first return and mask move together; the |k| columns
    shifted in from outside the grid get a zero cube and are masked out, so every label that
    stays valid is exact. `cube` is (..., A) in the last axis; `first_return` (A,); `mask` (R, A).
    """
    a = first_return.shape[-1]
    k = int(k)
    if k == 0:
        return cube, first_return, mask
    if abs(k) >= a:
        raise DatasetError(f"azimuth shift {k} is not smaller than the {a} columns")
    src = np.arange(a) - k
    return _take_columns(cube, first_return, mask, np.where(src < a, src, -1))


def doppler_flip_index(doppler_bins: int) -> np.ndarray:
    """Bin of velocity −v for each bin of velocity v on the fftshifted Doppler grid
    (v_i = (i − D//2)·Δv, `Geometry.doppler_velocities`): i → (2·(D//2) − i) mod D. For even D
    the bin −D/2 (which aliases with +D/2) maps to itself. Every bin has an exact partner."""
    d = int(doppler_bins)
    return (2 * (d // 2) - np.arange(d)) % d


@dataclass
class Sample:
    scene: int
    t: int


class FrameDataset(Dataset):
    """Frames of several scenes; each item is a dict of tensors:

    * `cube`: (D, R, A) f32 raw linear magnitude, or (K, D, R, A) with `history = K > 1`
      (frames t−K+1 … t, oldest first; only t ≥ K−1 are items, so no frame is invented);
    * `first_return`: (A,) int64 (R = no-hit) of frame t; `mask`: (R, A) bool;
    * `scene`, `t`: where it came from.

    `mirror_p` is the probability of the exact azimuth mirror (`mirror_frame`); it is applied
    only if the geometry has mirror partners for at least half of its columns.
    `frame_stride` keeps every n-th frame (1 = all).

    Doppler augmentations (training only; the first-return label and the mask are geometric,
    so both keep them exact):
    * `doppler_flip_p`: probability of v → −v (`doppler_flip_index`), the cube of the same
      geometry with every radial velocity reversed;
    * `doppler_roll`: with probability 1, a circular shift of the Doppler axis by a uniform
      whole number of bins in [0, D), the same for every cell (and every history frame) of the
      sample: an unknown constant radial-velocity offset, wrapped like the ambiguity itself.
    Both act on the Doppler axis (−3) of (D, R, A) and (K, D, R, A) cubes alike.

    `azimuth_shift` S (training only; default 0): a shift of the whole sample (every history
    frame alike) by a uniform whole number of columns in [−S, S] (`shift_frame`), applied after
    the mirror, so that a model cannot tie what it expects in a column to that column's
    place in the field of view of the five training drives.
    """

    def __init__(
        self,
        scenes: Iterable[Scene],
        history: int = 1,
        mirror_p: float = 0.0,
        frame_stride: int = 1,
        max_frames_per_scene: int | None = None,
        seed: int = 0,
        doppler_flip_p: float = 0.0,
        doppler_roll: bool = False,
        azimuth_shift: int = 0,
    ):
        self.scenes: dict[int, Scene] = {}
        for i, s in enumerate(scenes):
            key = s.number if s.number is not None else i
            if key in self.scenes:
                # Two drives under one number would leave one of them out of every epoch.
                raise DatasetError(
                    f"scenes {self.scenes[key].path} and {s.path} both have scene number {key}; "
                    "give each drive its own scene_N folder")
            self.scenes[key] = s
        if not self.scenes:
            raise DatasetError("a FrameDataset needs at least one scene")
        geoms = {(s.geometry.cube_shape()) for s in self.scenes.values()}
        if len(geoms) != 1:
            raise DatasetError(f"scenes have different cube shapes {sorted(geoms)}")
        first = next(iter(self.scenes.values()))
        self.geometry = first.geometry
        for s in self.scenes.values():
            if s.first_return is None:
                raise DatasetError(f"{s.path}: no labels (first_return.npy)")
        self.history = int(history)
        if self.history < 1:
            raise DatasetError(f"history must be >= 1, got {history}")
        self.partner = self.geometry.mirror_columns()
        self.mirror_ok = bool((self.partner >= 0).mean() >= 0.5)
        self.mirror_p = float(mirror_p) if self.mirror_ok else 0.0
        if not 0.0 <= float(doppler_flip_p) <= 1.0:
            raise DatasetError(f"doppler_flip_p must lie in [0, 1], got {doppler_flip_p}")
        self.doppler_flip_p = float(doppler_flip_p)
        self.doppler_roll = bool(doppler_roll)
        self.flip_index = doppler_flip_index(self.geometry.doppler_bins)
        if int(azimuth_shift) != azimuth_shift or not 0 <= int(azimuth_shift) < self.geometry.azimuth_bins // 2:
            raise DatasetError(
                f"azimuth_shift must be a whole number in [0, {self.geometry.azimuth_bins // 2}), got {azimuth_shift}")
        self.azimuth_shift = int(azimuth_shift)
        self.rng = np.random.default_rng(seed)
        self.samples: list[Sample] = []
        for n, s in self.scenes.items():
            ts = list(range(self.history - 1, s.frames, max(1, frame_stride)))
            if max_frames_per_scene is not None:
                ts = ts[:max_frames_per_scene]
            self.samples += [Sample(n, t) for t in ts]

    def __len__(self) -> int:
        return len(self.samples)

    def set_epoch(self, epoch: int, seed: int = 0) -> None:
        """Reseed the augmentation (each DataLoader worker draws from its own stream)."""
        self.rng = np.random.default_rng([seed, epoch])

    def __getitem__(self, i: int) -> dict:
        smp = self.samples[i]
        s = self.scenes[smp.scene]
        if self.history == 1:
            cube = s.cube(smp.t)
        else:
            cube = np.stack([s.cube(t) for t in range(smp.t - self.history + 1, smp.t + 1)])
        fr = s.first_return[smp.t]
        mask = s.mask
        if self.mirror_p > 0 and self.rng.random() < self.mirror_p:
            cube, fr, mask = mirror_frame(cube, fr, mask, self.partner)
        if self.azimuth_shift > 0:
            k = int(self.rng.integers(-self.azimuth_shift, self.azimuth_shift + 1))
            cube, fr, mask = shift_frame(cube, fr, mask, k)
        if self.doppler_flip_p > 0 and self.rng.random() < self.doppler_flip_p:
            cube = np.take(cube, self.flip_index, axis=-3)
        if self.doppler_roll:
            cube = np.roll(cube, int(self.rng.integers(0, self.geometry.doppler_bins)), axis=-3)
        return {
            "cube": torch.from_numpy(np.ascontiguousarray(cube, dtype=np.float32)),
            "first_return": torch.from_numpy(np.asarray(fr, dtype=np.int64)),
            "mask": torch.from_numpy(np.ascontiguousarray(mask)),
            "scene": smp.scene,
            "t": smp.t,
        }


def open_split(root: str | os.PathLike, numbers: Sequence[int]) -> list[Scene]:
    found = find_scenes(root)
    missing = [n for n in numbers if n not in found]
    if missing:
        raise DatasetError(f"{root}: scene folder(s) {['scene_%d' % n for n in missing]} missing")
    return [Scene(found[n]) for n in numbers]


def write_synthetic_scene(
    path: str | os.PathLike,
    geometry: Geometry,
    frames: int,
    seed: int = 0,
    dtype=np.float32,
    number: int = 1,
) -> Path:
    """A small learnable scene in the §4 format, for tests and smoke runs: per frame, a wall
    at a random range per column block (strong Doppler-peaked return there), noise elsewhere,
    and some no-hit columns. The first return is exactly the wall."""
    rng = np.random.default_rng(seed)
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    r, d, a = geometry.cube_shape()
    cubes = np.lib.format.open_memmap(path / "cubes.npy", mode="w+", dtype=dtype, shape=(frames, r, d, a))
    fr = np.full((frames, a), r, dtype=np.int16)
    for t in range(frames):
        cube = rng.rayleigh(0.05, size=(r, d, a)).astype(np.float32)
        blocks = max(1, a // 4)
        for b in range(blocks):
            cols = slice(b * a // blocks, (b + 1) * a // blocks)
            if rng.random() < 0.2:
                continue  # no-hit block
            rr = int(rng.integers(1, r - 1))
            dd = int(rng.integers(0, d))
            cube[rr, dd, cols] += 1.0
            fr[t, cols] = rr
        cubes[t] = cube.astype(dtype)
    cubes.flush()
    del cubes
    np.save(path / "first_return.npy", fr)
    np.save(path / "valid_mask.npy", geometry.valid_mask().astype(np.uint8))
    np.save(path / "timestamps.npy", np.arange(frames, dtype=np.float64) * 0.1)
    poses = np.zeros((frames, 7))
    poses[:, 6] = 1.0
    np.save(path / "poses.npy", poses)
    meta = {
        "version": 1,
        "name": path.name,
        "geometry": geometry.to_dict(),
        "sensor": None,
        "frames": frames,
        "cube_dtype": "f16" if dtype == np.float16 else "f32",
        "radar_extrinsic": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        "lidar_extrinsic": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        "split": None,
        "provenance": {"generator": "radar_ogm_train.data.write_synthetic_scene", "seed": seed, "scene_number": number},
    }
    (path / "scene.json").write_text(json.dumps(meta, indent=1))
    return path
