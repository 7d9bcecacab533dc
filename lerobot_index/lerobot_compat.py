"""Backport of LeRobot's fix for delta-timestamp queries on image datasets (huggingface/lerobot#4314).

In LeRobot 0.6.x every training sample reads its action chunk (`delta_timestamps`) with
`hf_dataset[key][indices]`; since `datasets` 4.4 a custom transform (LeRobot always sets one) makes that
fetch and decode whole rows, so a dataset with cameras stored as PNG in the parquet files decodes
`horizon x cameras` images per sample only to read the `action` floats (lerobot#4392). LeRobot 0.7 answers
the query from a per-column view instead; this installs the same idea on 0.6.x. The items are identical
(tested); a sample of the demo's dataset reads in ~1.2 ms instead of 6–9 ms.

Installed when `lerobot_index` is imported (LeRobot's plugin discovery does that in every `lerobot-*`
command, so LeRobot's own policies train with it too) and only on a LeRobot without the fix.
`LEROBOT_INDEX_KEEP_LEROBOT_QUERY=1` leaves LeRobot untouched.
"""

from __future__ import annotations

import os
from importlib.metadata import version

OPT_OUT_ENV = "LEROBOT_INDEX_KEEP_LEROBOT_QUERY"


def _lerobot_has_the_fix() -> bool:
    major, minor = (int(part) for part in version("lerobot").split(".")[:2])
    return (major, minor) >= (0, 7)


def _query_hf_dataset_by_column(self, query_indices: dict[str, list[int]]) -> dict:
    """`DatasetReader._query_hf_dataset` reading each key from a one-column view of the dataset.

    `select_columns` is a schema projection (no copy) that keeps LeRobot's column-wise transform, so a
    row gather on the view converts only that column. Views are rebuilt when `hf_dataset` is replaced.
    """
    import torch

    views = getattr(self, "_index_column_views", None)
    if views is None or views[0] is not self.hf_dataset:
        views = self._index_column_views = (self.hf_dataset, {})
    result = {}
    for key, indices in query_indices.items():
        if key in self._meta.video_keys:  # videos are decoded from their timestamps elsewhere
            continue
        if self._absolute_to_relative_idx is not None:
            indices = [self._absolute_to_relative_idx[i] for i in indices]
        view = views[1].get(key)
        if view is None:
            view = views[1][key] = self.hf_dataset.select_columns([key])
        result[key] = torch.stack(view[indices][key])
    return result


def install_delta_query_fix() -> bool:
    """Patch LeRobot's `DatasetReader` if it lacks the fix and the user has not opted out; True if patched."""
    if os.environ.get(OPT_OUT_ENV) == "1" or _lerobot_has_the_fix():
        return False
    from lerobot.datasets.dataset_reader import DatasetReader

    if DatasetReader._query_hf_dataset is not _query_hf_dataset_by_column:
        DatasetReader._lerobot_query_hf_dataset = DatasetReader._query_hf_dataset
        DatasetReader._query_hf_dataset = _query_hf_dataset_by_column
    return True
