"""rc-bench depth-codecs: each lossless depth codec on the real frames of ../shared/data/rgbd -- the
compression ratio (raw bytes over payload bytes) and the encode and decode time per frame (ms, median of
``repeat`` rounds per frame), each checked to round-trip exactly; and what three 640x480 cameras at 30 Hz
would send over a link with each (MB/s, from the median ratio)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import cv2
import numpy as np

from rclaser.interfaces import depthcodec

SHARED = Path(__file__).resolve().parents[3] / "shared" / "data" / "rgbd"


def real_frames(root: Path = SHARED) -> list[tuple[str, np.ndarray]]:
    """Every 16-bit depth image listed in the folder's MANIFEST_depth_stats.tsv."""
    manifest = (root / "MANIFEST_depth_stats.tsv").read_text().splitlines()[1:]
    out = []
    for line in manifest:
        rel = line.split("\t")[0]
        img = cv2.imread(str(root / rel), cv2.IMREAD_UNCHANGED)
        if img is not None and img.dtype == np.uint16 and img.ndim == 2:
            out.append((rel, img))
    return out


def bench_codecs(*, repeat: int = 5, root: Path = SHARED) -> dict:
    """Per codec: median ratio, encode and decode ms per frame; the frames' count."""
    frames = real_frames(root)
    if not frames:
        raise FileNotFoundError(f"no depth frames under {root} (the ../shared folder)")
    out: dict = {"frames": len(frames), "codecs": {}}
    for name in depthcodec.CODECS:
        if not name:
            continue
        ratios, enc, dec = [], [], []
        for _, img in frames:
            h, w = img.shape
            payload = depthcodec.encode(img, name)  # warm (numba compiles RVL once)
            assert np.array_equal(depthcodec.decode(payload, name, width=w, height=h), img)
            e, d = [], []
            for _ in range(repeat):
                t0 = time.perf_counter()
                payload = depthcodec.encode(img, name)
                t1 = time.perf_counter()
                depthcodec.decode(payload, name, width=w, height=h)
                t2 = time.perf_counter()
                e.append((t1 - t0) * 1000)
                d.append((t2 - t1) * 1000)
            ratios.append(img.nbytes / len(payload))
            enc.append(float(np.median(e)))
            dec.append(float(np.median(d)))
        ratio = float(np.median(ratios))
        out["codecs"][name] = {"ratio_median": round(ratio, 2), "ratio_min": round(min(ratios), 2),
                               "encode_ms_median": round(float(np.median(enc)), 2),
                               "decode_ms_median": round(float(np.median(dec)), 2),
                               "three_640x480_at_30hz_MB_s": round(3 * 640 * 480 * 2 * 30 / ratio / 1e6, 1)}
    return out


if __name__ == "__main__":
    print(json.dumps(bench_codecs(), indent=2))
