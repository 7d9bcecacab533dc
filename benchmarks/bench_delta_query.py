"""One training sample with its action chunk (`delta_timestamps`, the tiny InDex's horizon of 8) from a
dataset whose cameras are PNG frames in the parquet files, read by LeRobot's own reader: one `dataset[i]`
at a time, and 32 at a time through `__getitems__` (what LeRobot's DataLoader calls), with the number of
images each decodes. The earlier rows of `results/delta_query.json` (LeRobot 0.6.1's query, which decoded
every chunk row's images, and the per-column query the plugin patched in then) are kept for comparison.

Run: .venv/bin/python benchmarks/bench_delta_query.py [--root outputs/demo/convert/dataset]
     -> benchmarks/results/delta_query.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

OUT = Path(__file__).parent / "results" / "delta_query.json"
SAMPLES = 256
BATCH = 32
HORIZON = 8


def measure(read, order: np.ndarray) -> dict:
    """ms per sample and images decoded per sample of `read(indices)` over `order`, in chunks of BATCH."""
    from datasets.features.image import Image

    decodes = []
    decode = Image.decode_example
    Image.decode_example = lambda self, *a, **kw: decodes.append(1) or decode(self, *a, **kw)
    try:
        read([int(order[0])])  # opens the files once, as a data loader worker does
        decodes.clear()
        start = time.perf_counter()
        for i in range(0, len(order), BATCH):
            read([int(j) for j in order[i : i + BATCH]])
        per_sample = 1000 * (time.perf_counter() - start) / len(order)
    finally:
        Image.decode_example = decode
    return {
        "ms_per_sample": round(per_sample, 2),
        "ms_per_batch_32": round(BATCH * per_sample, 1),
        "images_decoded_per_sample": round(len(decodes) / len(order), 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", default="outputs/demo/convert/dataset", help="a PNG-frame LeRobotDataset")
    args = parser.parse_args()
    import lerobot
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    info = json.loads((Path(args.root) / "meta" / "info.json").read_text())
    dataset = LeRobotDataset(
        info.get("repo_id", "local/bench"),
        root=args.root,
        delta_timestamps={"action": [i / info["fps"] for i in range(HORIZON)]},
        video_backend="pyav",
    )
    order = np.random.default_rng(0).integers(0, len(dataset), SAMPLES)
    previous = json.loads(OUT.read_text()) if OUT.is_file() else {}
    key = f"lerobot_{lerobot.__version__.replace('.', '_')}"
    results: dict = {
        **{k: v for k, v in previous.items() if k.startswith(("lerobot_0_6", "per_column"))},
        "machine": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "dataset": {
            "frames": len(dataset),
            "cameras": len(dataset.meta.camera_keys),
            "camera_shape": dataset.meta.shapes[dataset.meta.camera_keys[0]],
            "video_keys": dataset.meta.video_keys,
        },
        "horizon": HORIZON,
        "load_average_before": round(os.getloadavg()[0], 2),
        key: {
            "one_at_a_time": measure(lambda indices: [dataset[i] for i in indices], order),
            "getitems_32": measure(dataset.__getitems__, order),
        },
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
