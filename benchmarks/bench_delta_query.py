"""One training sample with its action chunk (`delta_timestamps`, the tiny InDex's horizon of 8) from a
dataset whose cameras are PNG frames in the parquet files: LeRobot 0.6.1's own query vs the per-column
query of `lerobot_index.lerobot_compat` (LeRobot 0.7's fix), and how many images each decodes.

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
HORIZON = 8


def measure(dataset, query, order) -> dict:
    from datasets.features.image import Image
    from lerobot.datasets.dataset_reader import DatasetReader

    decodes = []
    decode = Image.decode_example
    installed = DatasetReader._query_hf_dataset
    DatasetReader._query_hf_dataset = query
    Image.decode_example = lambda self, *a, **kw: decodes.append(1) or decode(self, *a, **kw)
    try:
        dataset[int(order[0])]  # opens the files once, as a data loader worker does
        decodes.clear()
        start = time.perf_counter()
        for i in order:
            dataset[int(i)]
        per_sample = 1000 * (time.perf_counter() - start) / len(order)
    finally:
        DatasetReader._query_hf_dataset = installed
        Image.decode_example = decode
    return {
        "ms_per_sample": round(per_sample, 2),
        "ms_per_batch_32": round(32 * per_sample, 1),
        "images_decoded_per_sample": round(len(decodes) / len(order), 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", default="outputs/demo/convert/dataset", help="a PNG-frame LeRobotDataset")
    args = parser.parse_args()
    from lerobot.datasets.dataset_reader import DatasetReader
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_index import lerobot_compat

    info = json.loads((Path(args.root) / "meta" / "info.json").read_text())
    dataset = LeRobotDataset(
        info.get("repo_id", "local/bench"),
        root=args.root,
        delta_timestamps={"action": [i / info["fps"] for i in range(HORIZON)]},
        video_backend="pyav",
    )
    order = np.random.default_rng(0).integers(0, len(dataset), SAMPLES)
    results: dict = {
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
        "lerobot_0_6_1": measure(dataset, DatasetReader._lerobot_query_hf_dataset, order),
        "per_column": measure(dataset, lerobot_compat._query_hf_dataset_by_column, order),
    }
    results["speedup"] = round(
        results["lerobot_0_6_1"]["ms_per_sample"] / results["per_column"]["ms_per_sample"], 1
    )
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
