#!/usr/bin/env python3
"""The RaDelft cascade chain (radelft.md §3–§4) written straightforwardly in NumPy, timed on one
frame: the baseline for `cargo bench -p radar-ogm-frontend --bench frontend`.

Needs: Python 3.8+ and numpy (any recent version). Without numpy it prints a skip line and exits 0,
or 1 when the environment variable CI is `true` or `1` (scripts/test-all.sh sets it: in CI a check
that cannot run fails).

Usage:
  frontend_numpy_bench.py [--adc FRAME.npy] [--runs N] [--no-tdma] [--out CUBE.npy]
                          [--compare CUBE.npy [--max-rel-error 1e-4]] [--median-only]
  frontend_numpy_bench.py --write-adc FRAME.npy

--adc: complex64 (256, 128, 192) frame (samples, loops, channels), channel = 16*tx_slot + rx;
       without it a seeded synthetic frame is generated.
--write-adc: write that seeded synthetic frame and exit (input for `radar-ogm frontend`).
--compare: a cube written by `radar-ogm frontend` from the same frame; prints
       max |numpy - rust| / max |numpy| and the Doppler-fold agreement is not part of it; exits 1
       when the relative error exceeds --max-rel-error (default 1e-4) or the shapes differ.
The last line of output is `median_ms=<value>`.
"""
import os
import argparse
import sys
import time

try:
    import numpy as np
except ImportError:  # pragma: no cover
    print("NumPy benchmark skipped: numpy is not installed")
    sys.exit(1 if os.environ.get("CI", "").lower() in ("true", "1") else 0)

# RaDelft sensor (radar_ogm::SensorConfig::radelft)
TX_AZ = [0, 4, 8, 12, 16, 20, 24, 28, 32, 9, 10, 11]
TX_EL = [0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 4, 6]
RX_AZ = [0, 1, 2, 3, 11, 12, 13, 14, 46, 47, 48, 49, 50, 51, 52, 53]
N_TX, N_RX = 12, 16
N_RANGE, N_DOPPLER, N_AZ = 512, 128, 256
RANGE_CROP = (10, 500)
AZ_CROP = (8, 240)


def virtual_array():
    pos = [(TX_AZ[t] + RX_AZ[r], TX_EL[t]) for t in range(N_TX) for r in range(N_RX)]
    first = {}
    for v, (h, e) in enumerate(pos):
        if e == 0 and h not in first:
            first[h] = v
    ula = [first[h] for h in sorted(first)]
    pairs = []
    for k in range(N_TX - 1):
        for ra in range(N_RX):
            for rb in range(N_RX):
                a, b = k * N_RX + ra, (k + 1) * N_RX + rb
                if pos[a] == pos[b]:
                    pairs.append((a, b))
    return np.array(ula), np.array(pairs)


ULA, PAIRS = virtual_array()


def synthetic_frame(seed=42):
    """Uniform complex noise (±0.1 per part) plus four static point targets (amplitude 2–10 per
    sample; range-FFT bin, azimuth phase step across the 86-element ULA). Static, so the TDMA
    hypothesis test has a clear answer in the target cells."""
    rng = np.random.default_rng(seed)
    x = (rng.uniform(-0.1, 0.1, (256, 128, 192)) + 1j * rng.uniform(-0.1, 0.1, (256, 128, 192)))
    n = np.arange(256)[:, None, None]
    pos = np.array([TX_AZ[t] + RX_AZ[r] for t in range(N_TX) for r in range(N_RX)])[None, None, :]
    for amp, range_bin, sin_az in [(10.0, 61.3, 0.12), (4.0, 150.7, -0.41), (6.0, 233.2, 0.55), (2.0, 400.4, -0.05)]:
        x = x + amp * np.exp(1j * (2 * np.pi * range_bin * n / N_RANGE + np.pi * sin_az * pos))
    return x.astype(np.complex64)


def chain(adc, tdma=True):
    n_s, n_l, _ = adc.shape
    # 1–2. range: Hann, 512-point FFT / 512, crop
    x = adc * np.hanning(n_s).astype(np.float32)[:, None, None]
    x = np.fft.fft(x, N_RANGE, axis=0) / N_RANGE
    x = x[RANGE_CROP[0]:RANGE_CROP[0] + RANGE_CROP[1]]
    # 3–4. Doppler: Hann, 128-point FFT / 128, fftshift
    x = x * np.hanning(n_l).astype(np.float32)[None, :, None]
    x = np.fft.fftshift(np.fft.fft(x, N_DOPPLER, axis=1) / N_DOPPLER, axes=1)
    x = x.astype(np.complex64)
    r_bins = x.shape[0]
    fold = np.broadcast_to(np.arange(1, N_DOPPLER + 1, dtype=np.int16), (r_bins, N_DOPPLER)).copy()
    if tdma:
        # 6. TDMA: hypotheses h (0-based) → m = h − 6 (b > 64, 1-based) or h − 5 (b ≤ 64)
        b = np.arange(1, N_DOPPLER + 1)
        h = np.arange(N_TX)
        m = np.where(b[:, None] > N_DOPPLER // 2, h[None, :] - 6, h[None, :] - 5)
        u = b[:, None] + N_DOPPLER * m                      # (D, H) 1-based unfolded index
        dphi = 2 * np.pi * (u - N_DOPPLER // 2) / (N_TX * N_DOPPLER)
        xa, xb = x[:, :, PAIRS[:, 0]], x[:, :, PAIRS[:, 1]]   # (R, D, P)
        prod = np.cumsum(xa * np.conj(xb), axis=2)          # Σ_{p≤n} x_A conj(x_B)
        theta = np.abs(np.angle(prod[:, :, :, None] * np.exp(1j * dphi).astype(np.complex64)[None, :, None, :]))  # (R, D, P, H)
        best = np.argmin(theta, axis=3)                      # (R, D, P)
        counts = (best[..., None] == h).sum(axis=2)          # (R, D, H)
        hstar = np.argmax(counts, axis=2)                    # first max = smallest h
        step = np.take_along_axis(np.broadcast_to(dphi, (r_bins,) + dphi.shape), hstar[..., None], axis=2)[..., 0]
        fold = np.take_along_axis(np.broadcast_to(u, (r_bins,) + u.shape), hstar[..., None], axis=2)[..., 0]
        slot = np.arange(adc.shape[2]) // N_RX
        x = x * np.exp(-1j * step[..., None] * slot[None, None, :]).astype(np.complex64)
    # azimuth: ULA in position order, Hann, 256-point FFT, fftshift, crop, magnitude
    y = x[:, :, ULA] * np.hanning(len(ULA)).astype(np.float32)
    y = np.fft.fftshift(np.fft.fft(y, N_AZ, axis=2), axes=2)
    cube = np.abs(y[:, :, AZ_CROP[0]:AZ_CROP[0] + AZ_CROP[1]]).astype(np.float32)
    return cube, fold.astype(np.int16)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--adc")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--no-tdma", action="store_true")
    ap.add_argument("--out")
    ap.add_argument("--compare")
    ap.add_argument("--median-only", action="store_true")
    ap.add_argument("--write-adc")
    ap.add_argument("--max-rel-error", type=float, default=1e-4)
    args = ap.parse_args()
    if args.write_adc:
        np.save(args.write_adc, synthetic_frame())
        print(f"wrote the seeded synthetic RaDelft frame to {args.write_adc}")
        return 0
    adc = np.load(args.adc) if args.adc else synthetic_frame()
    if adc.shape != (256, 128, 192):
        print(f"NumPy benchmark skipped: frame shape {adc.shape} is not RaDelft's (256, 128, 192)")
        return 1 if args.compare else 0
    adc = adc.astype(np.complex64)
    times = []
    cube = fold = None
    for _ in range(max(1, args.runs)):
        t0 = time.perf_counter()
        cube, fold = chain(adc, tdma=not args.no_tdma)
        times.append((time.perf_counter() - t0) * 1e3)
    if args.out:
        np.save(args.out, cube)
    status = 0
    if args.compare:
        other = np.load(args.compare)
        if other.shape != cube.shape:
            print(f"{args.compare}: shape {other.shape}, the NumPy chain gives {cube.shape}")
            return 1
        rel = np.abs(cube - other).max() / np.abs(cube).max()
        ok = bool(rel <= args.max_rel_error)
        print(f"max |numpy − rust| / max = {rel:.3e} (bound {args.max_rel_error:.0e}): {'ok' if ok else 'MISMATCH'}")
        status = 0 if ok else 1
    med = float(np.median(times))
    if not args.median_only:
        print(f"NumPy chain, radelft frame, TDMA {'off' if args.no_tdma else 'on'}: "
              f"runs {['%.0f' % t for t in times]} ms")
    print(f"median_ms={med:.3f}")
    return status


if __name__ == "__main__":
    sys.exit(main())
