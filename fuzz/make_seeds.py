#!/usr/bin/env python3
"""Write seed inputs for the fuzz targets under fuzz/corpus/TARGET/ (valid files of each format,
so that libFuzzer starts inside the parsers rather than at their first check).

Run with the project's .venv (NumPy, SciPy): `.venv/bin/python fuzz/make_seeds.py`.
`scripts/fuzz-all.sh` runs it when a target's corpus folder is empty. Deterministic (seed 0).
"""
import io
import json
import pathlib
import struct
import subprocess

import numpy as np
import scipy.io

ROOT = pathlib.Path(__file__).resolve().parent
REPO = ROOT.parent
rng = np.random.default_rng(0)


def put(target: str, name: str, data: bytes) -> None:
    d = ROOT / "corpus" / target
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(data)


def npy_bytes(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=False)
    return buf.getvalue()


def mat_bytes(variables: dict, compress: bool) -> bytes:
    buf = io.BytesIO()
    scipy.io.savemat(buf, variables, do_compression=compress, format="5")
    return buf.getvalue()


# npy_read: every element type and rank the project reads, plus Fortran order and big endian.
arrays = {
    "f32_1d": np.arange(5, dtype="<f4"),
    "f32_3d": rng.random((2, 3, 4), dtype=np.float32),
    "f64_1d": np.linspace(0, 1, 4),
    "f64_2d": rng.random((3, 7)),
    "i16_2d": np.arange(12, dtype="<i2").reshape(3, 4),
    "u8_2d": np.arange(6, dtype=np.uint8).reshape(2, 3),
    "bool_1d": np.array([True, False, True]),
    "c64_3d": (rng.random((2, 2, 3)) + 1j * rng.random((2, 2, 3))).astype(np.complex64),
    "f64_fortran": np.asfortranarray(rng.random((3, 7))),
    "f32_big_endian": np.arange(6, dtype=">f4").reshape(2, 3),
}
for name, a in arrays.items():
    put("npy_read", name + ".npy", npy_bytes(a))

# lidar_scan: a KITTI .bin and (N, 4) / (N, 3) .npy scans.
pts = (rng.random((20, 4), dtype=np.float32) * [40, 40, 3, 1] - [20, 20, 1.5, 0]).astype("<f4")
put("lidar_scan", "kitti.bin", pts.tobytes())
put("lidar_scan", "n4.npy", npy_bytes(pts))
put("lidar_scan", "n3.npy", npy_bytes(np.ascontiguousarray(pts[:, :3])))

# adc_file: one compact frame (128 samples, 32 loops, 12 channels), raw f32 I/Q and complex64 .npy.
adc = ((rng.standard_normal((128, 32, 12)) + 1j * rng.standard_normal((128, 32, 12))) * 100).astype(np.complex64)
put("adc_file", "frame.bin", adc.tobytes())
put("adc_file", "frame.npy", npy_bytes(adc))

# mat_file: the four RaDelft variables on the target's geometry (R 4, D 4, A 3), column-major as
# MATLAB writes; compressed (MATLAB's default v7 `save`) and not.
R, D, A = 4, 4, 3
mats = {
    "pow": {"radarCube": rng.random((R, D, A)).astype(np.float32)},
    "pow_double": {"radarCube": rng.random((R, D, A))},
    "ele": {"elevationIndex": rng.integers(1, 35, (R, D, A)).astype(np.uint8)},
    "dopfold": {"dopplerFold": rng.integers(1, 2 * D, (R, D)).astype(np.int16)},
    "timestamps": {"unixDateTime": 1.69e9 + np.arange(5.0)[None, :] * 0.1},
    "all": {
        "radarCube": rng.random((R, D, A)).astype(np.float32),
        "elevationIndex": rng.integers(1, 35, (R, D, A)).astype(np.uint8),
    },
}
for name, v in mats.items():
    put("mat_file", name + "_z.mat", mat_bytes(v, True))
    put("mat_file", name + ".mat", mat_bytes(v, False))

# json_configs: every JSON file committed in the repository (configs, model cards, presets).
tracked = subprocess.run(["git", "ls-files", "*.json"], cwd=REPO, capture_output=True, text=True, check=True)
for rel in sorted(tracked.stdout.split()):
    p = REPO / rel
    if p.stat().st_size <= 64_000:
        put("json_configs", rel.replace("/", "_"), p.read_bytes())
put("json_configs", "empty_object.json", b"{}")

# scene_folder: byte 0 picks the file to replace; seeds replace each with a plausible array.
replacements = [
    b'{"name": "fuzz"}',
    npy_bytes(np.zeros((2, 128, 32, 64), dtype=np.float16)),
    npy_bytes(np.array([0.0, 0.1])),
    npy_bytes(np.tile(np.array([0, 0, 0, 0, 0, 0, 1.0]), (2, 1))),
    npy_bytes(np.full((2, 64), 128, dtype=np.uint16)),
    npy_bytes(np.ones((128, 64), dtype=bool)),
    npy_bytes(np.array([[5.0, 0.0, -1.0, 0.1]], dtype=np.float32)),
]
for i, body in enumerate(replacements):
    put("scene_folder", f"file{i}", bytes([i]) + body)

# onnx_metadata: each kind with valid metadata ("g" = the compact geometry) and its output shape.
r_bins, a_bins = 128, 64
outputs = {0: [-1, a_bins, r_bins + 1], 1: [-1, 1, r_bins, a_bins], 2: [-1, 16, r_bins, a_bins], 3: [-1, a_bins, r_bins + 1]}
names = {0: "first_return", 1: "polarnet", 2: "temporal_encoder", 3: "temporal_fusion_head"}
for k, name in names.items():
    text = f"{name}\n1\ndse\ng".encode()
    put("onnx_metadata", f"{name}", bytes([k, 0x0F]) + text + b"\0" + struct.pack(f"<{len(outputs[k])}q", *outputs[k]))

# radelft_files: byte 0 picks the parser (0 LiDAR sweep .npy, 1 odometry topic, 2 file name).
sweep = rng.random((10, 4), dtype=np.float32) * 20
put("radelft_files", "sweep_plain", b"\x00" + npy_bytes(sweep))
put("radelft_files", "sweep_fortran_f64", b"\x00" + npy_bytes(np.asfortranarray(sweep.astype(np.float64))))
st = np.zeros(6, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "u1"), ("ring", "<u2"), ("timestamp", "<f8")])
st["x"], st["y"], st["z"] = 5.0, np.arange(6.0), -1.0
st["x"][2] = np.nan
put("radelft_files", "sweep_structured", b"\x00" + npy_bytes(st))
put("radelft_files", "sweep_structured_be", b"\x00" + npy_bytes(st.astype(st.dtype.newbyteorder(">"))))
messages = [
    {"_timestamp_ns": 1690000000000000000 + i * 50_000_000,
     "pose": {"pose": {"position": {"x": i * 0.5, "y": 0.0, "z": 0.0},
                       "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}}}
    for i in range(3)
]
wrapped = '{"topic_info": {"name": "/gps_odom", "msg_type": "nav_msgs/Odometry"}, "messages": [\n' + ",\n".join(json.dumps(m) for m in messages) + "\n]}"
put("radelft_files", "topic_wrapped", b"\x01" + wrapped.encode())
put("radelft_files", "topic_lines", b"\x01" + "\n".join(json.dumps(m) for m in messages).encode())
ros1 = {"header": {"stamp": {"secs": 1690000000, "nsecs": 5}}, "transform": {"translation": {"x": 1, "y": 2, "z": 3}, "rotation": {"x": 0, "y": 0, "z": 0.7071, "w": 0.7071}}}
put("radelft_files", "topic_ros1", b"\x01" + json.dumps(ros1).encode())
for name in ("001690000000.123456789.npy", "12.5.npy"):
    put("radelft_files", "name_" + name, b"\x02" + name.encode())

# The byte-driven targets: a few random inputs of different lengths.
for target in ("soft_render", "cfar_map", "warp", "label_points", "frontend"):
    for n in (16, 256, 4096):
        put(target, f"random{n}", rng.integers(0, 256, n, dtype=np.uint8).tobytes())

print(f"seeds written under {ROOT / 'corpus'}")
