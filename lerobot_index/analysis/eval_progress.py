"""The finished episodes of an interrupted `lerobot-index eval`, kept so that running it again does the rest.

Every eval episode is seeded on its own (env seed and policy noise `seed + i`), so its record does not depend
on when, in which process or next to which other episodes it ran. An eval writes each finished episode to
`OUT/episodes.partial/` with the settings and checkpoint it ran with; the same eval run again (any `workers`,
`n_episodes` or `tasks`) takes the episodes it finds there and runs only the others. Other settings, or a
checkpoint whose files changed, start over. The folder is removed once `episodes.json` is written.
"""

from __future__ import annotations

import hashlib
import json
import logging
import shutil
from dataclasses import asdict
from pathlib import Path

logger = logging.getLogger(__name__)

PARTIAL_DIR = "episodes.partial"
# Settings that choose which episodes run or how they are shared out, never what one episode records.
_NOT_IN_RECORDS = ("output_dir", "tasks", "n_episodes", "workers")


def checkpoint_digest(policy_path: Path, pattern: str = "*") -> str:
    """SHA-256 over the names and bytes of the files of a `pretrained_model/` folder (those matching
    `pattern`: "*.safetensors" for the weights alone)."""
    digest = hashlib.sha256()
    for path in sorted(p for p in Path(policy_path).glob(pattern) if p.is_file()):
        digest.update(path.name.encode())
        with path.open("rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                digest.update(block)
    return digest.hexdigest()


def episode_key(settings) -> dict:
    """What an episode's record depends on besides its task and index: the eval settings that shape it and
    the checkpoint's content (a retrained checkpoint at the same path is another policy)."""
    key = {k: str(v) if isinstance(v, Path) else v for k, v in asdict(settings).items()}
    for name in _NOT_IN_RECORDS:
        key.pop(name)
    key["checkpoint_sha256"] = checkpoint_digest(settings.policy_path)
    return key


class EpisodeProgress:
    """`OUT/episodes.partial/`: `key.json` (see `episode_key`) and one `<task>_<episode>.json` per finished
    episode. Worker processes add their own episodes; each file is written whole, then renamed into place."""

    def __init__(self, output_dir: Path):
        self.folder = Path(output_dir) / PARTIAL_DIR

    def start(self, key: dict) -> dict[tuple[str, int], dict]:
        """The episodes finished before under the same key, by (task, episode); those of another key are
        dropped and the folder is set up for `key`."""
        key_file = self.folder / "key.json"
        if key_file.is_file() and json.loads(key_file.read_text()) == key:
            finished = {}
            for path in sorted(self.folder.glob("*_*.json")):
                record = json.loads(path.read_text())
                finished[(record["task"], record["episode"])] = record
            return finished
        if self.folder.exists():
            logger.info("%s: finished episodes of other settings or another checkpoint, dropped", self.folder)
            shutil.rmtree(self.folder)
        self.folder.mkdir(parents=True)
        key_file.write_text(json.dumps(key, indent=2) + "\n")
        return {}

    def add(self, record: dict) -> None:
        path = self.folder / f"{record['task']}_{record['episode']}.json"
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(record) + "\n")
        tmp.replace(path)

    def clear(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)
