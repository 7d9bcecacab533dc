"""The results store: a comparison's records without its data and checkpoints, to go on elsewhere."""

from __future__ import annotations

import gzip
import logging
import shutil
from pathlib import Path

from lerobot_index.steps import DONE_MARKER

logger = logging.getLogger(__name__)


def dataset_fingerprint(root: Path) -> str:
    """sha256 of every frame's episode index and action: equal for a dataset rebuilt from the same demos."""
    import hashlib

    import numpy as np
    import pyarrow.parquet as pq

    digest = hashlib.sha256()
    for file in sorted((Path(root) / "data").rglob("*.parquet")):
        table = pq.read_table(file, columns=["episode_index", "frame_index", "action"])
        for column in ("episode_index", "frame_index", "action"):
            values = table.column(column).to_pylist()
            digest.update(np.asarray(values, dtype=np.float64).tobytes())
    return digest.hexdigest()[:16]


class ResultsStore:
    """A comparison's records without its data and checkpoints (each step's run.json and marker, every
    eval's episodes, the sweep, the table): small enough to commit, so that a comparison longer than one
    sitting goes on from another machine. Steps recorded here are skipped, and redone only when a step that
    still has to run needs their outputs (the dataset, a Stage-1 checkpoint); a rebuilt dataset must equal
    the recorded one (`dataset_fingerprint`)."""

    SKIPPED_DIRS = frozenset({"train", "dataset", "videos"})
    MAX_BYTES = 5_000_000  # a larger record is stored gzip-compressed (an eval's episodes: 5 MB -> 0.8 MB)
    PACKED = ".store.gz"  # only the store's own compressed copies: a step's own .gz outputs stay as they are

    def __init__(self, root: Path):
        self.root = Path(root)

    def check_config(self, config_text: str) -> None:
        recorded = self.root / "config.json"
        if recorded.is_file() and recorded.read_text() != config_text:
            raise ValueError(
                f"{recorded} records another configuration than this one: its results cannot be mixed with "
                "this run's (use another --results-dir, or delete that one to start over)"
            )

    def import_records(self, out: Path, folders: list[str]) -> list[str]:
        imported = []
        for folder in folders:
            source = self.root / folder
            if (source / ".done").is_file() and not (out / folder / ".done").is_file():
                shutil.copytree(source, out / folder, dirs_exist_ok=True)
                for packed in (out / folder).rglob(f"*{self.PACKED}"):
                    packed.with_name(packed.name.removesuffix(self.PACKED)).write_bytes(
                        gzip.decompress(packed.read_bytes())
                    )
                    packed.unlink()
                imported.append(folder)
        return imported

    def export(self, out: Path, folder: str) -> None:
        """Replace the store's record of step `folder` with the finished one in `out` (a step redone leaves
        none of its old files behind). The marker goes last, so that an export cut off midway leaves no
        record taken for finished (`export_unrecorded` redoes it)."""
        source, stored = out / folder, self.root / folder
        (stored / DONE_MARKER).unlink(missing_ok=True)  # first: a removal cut off midway keeps no marker
        shutil.rmtree(stored, ignore_errors=True)  # step folders never nest
        stored.mkdir(parents=True)
        for path in sorted(source.rglob("*")):
            relative = path.relative_to(source)
            if not path.is_file() or self.SKIPPED_DIRS & set(relative.parts[:-1]):
                continue
            if relative == Path(DONE_MARKER) or path.suffix == ".hdf5":
                continue
            target = stored / relative
            target.parent.mkdir(parents=True, exist_ok=True)
            if path.stat().st_size > self.MAX_BYTES:
                packed = gzip.compress(path.read_bytes(), mtime=0)  # mtime=0: the same record, the same bytes
                if len(packed) <= self.MAX_BYTES:
                    target.with_name(target.name + self.PACKED).write_bytes(packed)
                else:
                    logger.warning("%s: %d bytes compressed, not stored (too large)", path, len(packed))
                continue
            shutil.copy2(path, target)
        shutil.copy2(out / "config.json", self.root / "config.json")
        shutil.copy2(source / DONE_MARKER, stored / DONE_MARKER)

    def export_unrecorded(self, out: Path, folders: list[str]) -> list[str]:
        """Export the steps finished in `out` that this store has no finished record of (an earlier
        invocation was killed between finishing a step and exporting it)."""
        exported = []
        for folder in folders:
            if (out / folder / DONE_MARKER).is_file() and not (self.root / folder / DONE_MARKER).is_file():
                self.export(out, folder)
                exported.append(folder)
        return exported

    def export_results(self, out: Path) -> None:
        for name in ("results.json", "results.md", "funnel.png", "config.json"):
            if (out / name).is_file():
                shutil.copy2(out / name, self.root / name)
