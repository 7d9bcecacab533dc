"""`lerobot-train` (run as `torchrun ... record_rank_weights.py <lerobot-train flags>`) that also writes each
process's policy weights after its last update to `$INDEX_RANK_WEIGHTS/rank<r>.safetensors`.

LeRobot saves only the main process's weights; the distributed training test compares every replica's."""

import os
from pathlib import Path

from lerobot.scripts.lerobot_train import main
from safetensors.torch import save_file

from lerobot_index.modeling_index import IndexPolicy

_update = IndexPolicy.update


def update_and_record(self: IndexPolicy) -> None:
    _update(self)
    out = Path(os.environ["INDEX_RANK_WEIGHTS"])
    if int(self.train_step) == int(os.environ["INDEX_LAST_STEP"]):
        out.mkdir(parents=True, exist_ok=True)
        state = {k: v.detach().cpu().contiguous() for k, v in self.state_dict().items()}
        save_file(state, str(out / f"rank{os.environ['RANK']}.safetensors"))


if __name__ == "__main__":
    IndexPolicy.update = update_and_record
    main()
