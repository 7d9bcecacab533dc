"""γ throughput: batched pytorch-kinematics FK (ours) vs a MuJoCo `mj_forward` loop, same configurations.

Both compute the full pipeline from 6 actuated joint angles to γ (coupling, fingertips, aperture, bounds).
Run: .venv/bin/python benchmarks/bench_gamma_fk.py   -> benchmarks/results/gamma_fk.json
"""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path

import mujoco
import numpy as np
import torch

from lerobot_index.intent import IntentBounds, get_hand_model

N = 20_000
REPEATS = 3
OUT = Path(__file__).parent / "results" / "gamma_fk.json"


def best_of(fn, repeats=REPEATS) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def mujoco_gamma(hand, model, data, adr, bodies, full_qpos, bounds) -> np.ndarray:
    out = np.empty(len(full_qpos))
    offsets = hand.fingertip_offsets
    for i, q in enumerate(full_qpos):
        data.qpos[adr] = q
        mujoco.mj_forward(model, data)
        tips = data.xpos[bodies] + np.einsum("fij,fj->fi", data.xmat[bodies].reshape(-1, 3, 3), offsets)
        out[i] = bounds.gamma(float(np.linalg.norm(tips[0] - tips[1:].mean(axis=0))))
    return out


def mujoco_kinematics_only(model, data, adr, full_qpos) -> None:
    """MuJoCo's floor: just set qpos and run mj_kinematics, no tip or γ work in Python."""
    for q in full_qpos:
        data.qpos[adr] = q
        mujoco.mj_kinematics(model, data)


def main() -> None:
    results = {
        "machine": f"{platform.processor() or platform.machine()}, {torch.get_num_threads()} torch threads",
        "n_configs": N,
        "hands": {},
    }
    for name in ("fdh6", "inspire"):
        hand = get_hand_model(name)
        q = hand.normalized_to_joints(np.random.default_rng(0).uniform(-1, 1, (N, 6)))
        bounds = IntentBounds(0.02, 0.18)
        model = mujoco.MjModel.from_xml_string(hand.mjcf_xml)
        data = mujoco.MjData(model)
        adr = [model.jnt_qposadr[model.joint(j).id] for j in hand.mjcf_joint_names]
        bodies = [model.body(b).id for b in hand.fingertip_frames]
        full = hand.full_qpos(q)
        q32 = torch.from_numpy(q).float()
        hand.aperture(q[:8])
        hand.aperture(q32[:8])  # build both chains outside the timing

        t_pk64 = best_of(lambda: bounds.gamma(hand.aperture(q)))  # noqa: B023
        t_pk32 = best_of(lambda: bounds.gamma(hand.aperture(q32)))  # noqa: B023
        t_mj = best_of(lambda: mujoco_gamma(hand, model, data, adr, bodies, hand.full_qpos(q), bounds), 1)  # noqa: B023
        t_kin = best_of(lambda: mujoco_kinematics_only(model, data, adr, full), 1)  # noqa: B023
        err = np.abs(
            bounds.gamma(hand.aperture(q)) - mujoco_gamma(hand, model, data, adr, bodies, full, bounds)
        ).max()
        results["hands"][name] = {
            "pytorch_kinematics_float64_per_s": round(N / t_pk64),
            "pytorch_kinematics_float32_per_s": round(N / t_pk32),
            "mujoco_mj_forward_loop_per_s": round(N / t_mj),
            "mujoco_mj_kinematics_only_per_s": round(N / t_kin),
            "ratio_float64_vs_mujoco": round(t_mj / t_pk64, 2),
            "ratio_float32_vs_mujoco": round(t_mj / t_pk32, 2),
            "max_abs_gamma_difference": float(err),
        }
        print(name, results["hands"][name])
    results["versions"] = {"torch": torch.__version__, "mujoco": mujoco.__version__}
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
