#!/usr/bin/env bash
# The install a LeRobot user makes, proven end to end with plain pip (no uv, no clone on the path):
#   1. build the wheel from this checkout, install it into a fresh Python 3.12 venv with plain pip;
#   2. the core works without robosuite: the presets ship, `lerobot-index presets` / `hands` run;
#   3. add the simulator as the README says ([sim] extra + robosuite without its requirements);
#   4. collect one scripted Lift demo, `lerobot-index convert` it, `lerobot-train --policy.type=index`
#      for a few updates on it;
#   5. remove robosuite again: training, `lerobot-index annotate` and a robomimic conversion still run.
# Usage: .ci/check_install.sh [WORKDIR]   (default: a new temporary folder; removed on success)
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$(mktemp -d -t index-install-XXXXXX)}
mkdir -p "$work"
cd "$work"
export HF_HUB_OFFLINE=1 MUJOCO_GL=egl TOKENIZERS_PARALLELISM=false PIP_DISABLE_PIP_VERSION_CHECK=1
py=""
for candidate in "$(pyenv root 2>/dev/null)"/versions/3.12*/bin/python python3.12; do
  if command -v "$candidate" >/dev/null 2>&1; then py=$(command -v "$candidate"); break; fi
done
[ -n "$py" ] || { echo "error: Python 3.12 not found" >&2; exit 1; }
step() { printf '\n== %s\n' "$*"; }

step "wheel from $repo"
rm -rf dist && "$py" -m pip wheel --quiet --no-deps --wheel-dir dist "$repo"
wheel=$(ls dist/lerobot_policy_index-*.whl)
echo "$wheel"

step "fresh venv, plain pip install of the wheel (core)"
rm -rf venv && "$py" -m venv venv
venv/bin/pip install --quiet "$wheel"
venv/bin/pip check
if venv/bin/python -c "import robosuite" 2>/dev/null; then echo "error: the core pulled in robosuite" >&2; exit 1; fi
venv/bin/python -c "import lerobot; print('lerobot', lerobot.__version__)"
venv/bin/lerobot-index presets | tee presets.txt
grep -q "site-packages/lerobot_index/policies_configs/index_full_stage1.json" presets.txt
venv/bin/lerobot-index hands

step "the simulator: [sim] extra, then robosuite without its requirements"
venv/bin/pip install --quiet "${wheel}[sim]"
venv/bin/pip install --quiet --no-deps robosuite==1.5.2
venv/bin/python -c "import numpy, robosuite; print('robosuite', robosuite.__version__, 'numpy', numpy.__version__)" 2>/dev/null

step "collect one Lift demo and convert it"
rm -rf data
venv/bin/lerobot-index collect --task Lift --hand fdh6 --episodes 1 --out data/lift.hdf5
venv/bin/lerobot-index convert data/lift.hdf5 --repo-id local/install_check --root data/dataset \
  --image-size 32 --cameras global=agentview --camera-fovy global=none --no-videos --aperture signed

train() {  # $1: output folder
  venv/bin/lerobot-train --policy.type=index --policy.stage=1 --policy.device=cpu --policy.push_to_hub=false \
    --dataset.repo_id=local/install_check --dataset.root=data/dataset --dataset.video_backend=pyav \
    --batch_size=4 --steps=3 --save_freq=3 --log_freq=1 --num_workers=0 \
    --output_dir="$1"
}
step "lerobot-train --policy.type=index (3 updates)"
rm -rf train_sim && train train_sim
test -f train_sim/checkpoints/last/pretrained_model/model.safetensors

step "without robosuite: training, annotate and a robomimic conversion still run"
venv/bin/pip uninstall --quiet -y robosuite
rm -rf train_core && train train_core
rm -rf data/annotated
venv/bin/lerobot-index annotate --repo-id local/install_check --root data/dataset --output-dir data/annotated \
  --aperture signed
# A robomimic-format file (images as stored, base-frame poses), written here with h5py.
venv/bin/python - <<'EOF'
import json

import h5py
import numpy as np
from scipy.spatial.transform import Rotation

from lerobot_index.envs.dex_sim import PALM_DOWN
from lerobot_index.intent import get_hand_model

rng, steps, hand = np.random.default_rng(0), 20, get_hand_model("fdh6")
env_args = {"env_name": "Lift", "type": 1, "env_kwargs": {"robots": ["GR1FixedLowerBody"], "control_freq": 20}}
with h5py.File("data/robomimic.hdf5", "w") as f:
    data = f.create_group("data")
    data.attrs["env_args"] = json.dumps(env_args)
    obs = data.create_group("demo_0/obs")
    y, x = np.mgrid[0:32, 0:32]
    frames = [np.stack([(x * 8 + 3 * t) % 256, y * 8, np.full_like(x, 9 * t)], -1) for t in range(steps)]
    obs["agentview_image"] = np.asarray(frames, dtype=np.uint8)
    obs["robot0_base_to_right_eef_pos"] = np.cumsum(rng.normal(0, 0.01, (steps, 3)), 0)
    turn = Rotation.from_rotvec(np.cumsum(rng.normal(0, 0.02, (steps, 3)), 0))
    obs["robot0_base_to_right_eef_quat_site"] = (turn * Rotation.from_matrix(PALM_DOWN)).as_quat()
    qpos = np.zeros((steps, len(hand.mjcf_joint_names)))
    qpos[:, [hand.mjcf_joint_names.index(j) for j in hand.joint_names]] = np.linspace(0, 1, steps)[:, None]
    obs["robot0_right_gripper_qpos"] = qpos
    data["demo_0/actions"] = rng.uniform(-1, 1, (steps, 30))
EOF
rm -rf data/robomimic_dataset
venv/bin/lerobot-index convert data/robomimic.hdf5 --repo-id local/install_check_rm --root data/robomimic_dataset \
  --cameras global=agentview --no-videos

step "install check passed"
[ $# -ge 1 ] || rm -rf "$work"
