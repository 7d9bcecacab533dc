"""The paper's training presets, ablations and baselines as `lerobot-train` JSON configs.

Installed as `lerobot_index.policies_configs`, so a non-editable install finds them as well as a clone:
`lerobot-index presets` lists them with their paths, for `lerobot-train --config_path=<path>`.
"""

from __future__ import annotations

from pathlib import Path

PRESETS_DIR = Path(__file__).resolve().parent


def preset_names() -> list[str]:
    """Names of the shipped presets (file names without `.json`)."""
    return sorted(p.stem for p in PRESETS_DIR.glob("*.json"))


def preset_path(name: str) -> Path:
    """The shipped preset called `name` (with or without `.json`); KeyError naming the known ones."""
    path = PRESETS_DIR / f"{name.removesuffix('.json')}.json"
    if not path.is_file():
        raise KeyError(f"no preset {name!r}; shipped presets: {', '.join(preset_names())}")
    return path
