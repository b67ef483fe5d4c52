"""Copy a dataset with `cubes.npy` stored as float16 (half the disk and page cache; the
training reads either). Labels and the other files are copied unchanged; `scene.json` gets
`"cube_dtype": "f16"`. The Rust `SceneReader` reads f32 cubes only, so keep the f32 original
for the Rust side.

    python -m radar_ogm_train.to_f16 data/sim data/sim_f16
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .data import Scene, find_scenes


def convert(src: Path, dst: Path) -> None:
    for n, path in find_scenes(src).items():
        scene = Scene(path, require_labels=False)
        out = dst / path.name
        out.mkdir(parents=True, exist_ok=True)
        for f in path.iterdir():
            if f.name in ("cubes.npy", "scene.json"):
                continue
            if f.is_dir():
                shutil.copytree(f, out / f.name, dirs_exist_ok=True)
            else:
                shutil.copy2(f, out / f.name)
        half = np.lib.format.open_memmap(out / "cubes.npy", mode="w+", dtype=np.float16, shape=scene.cubes.shape)
        big = float(np.finfo(np.float16).max)
        for t in tqdm(range(scene.frames), desc=f"{path.name} → f16", leave=False):
            frame = np.asarray(scene.cubes[t], dtype=np.float32)
            if frame.max(initial=0.0) > big:
                raise ValueError(f"{path / 'cubes.npy'} frame {t}: magnitude {frame.max()} overflows float16")
            half[t] = frame.astype(np.float16)
        half.flush()
        meta = dict(scene.meta, cube_dtype="f16")
        (out / "scene.json").write_text(json.dumps(meta, indent=2))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("src")
    ap.add_argument("dst")
    a = ap.parse_args(argv)
    convert(Path(a.src), Path(a.dst))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
