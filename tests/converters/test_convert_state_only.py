"""A state-only conversion (`--cameras none`) renders nothing and writes exactly the state columns of the
same conversion with cameras."""

from __future__ import annotations

import numpy as np
from lerobot_index.converters.convert import EXIT_OK, convert

from lerobot_index.envs.dex_sim import DexSim
from lerobot_index.errors import UserError
from tests.converters.conftest import options


def _table(root):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("local/lift", root=root, video_backend="pyav")
    return ds, ds.hf_dataset.with_format("numpy")


def test_a_state_only_conversion_has_the_camera_conversions_state_columns(
    converted, lift_demos, tmp_path, monkeypatch
):
    renders = []
    render = DexSim.render_camera
    monkeypatch.setattr(DexSim, "render_camera", lambda *a, **k: renders.append(1) or render(*a, **k))
    result = convert([lift_demos], options(tmp_path / "state", cameras={}, camera_fovy={}))
    assert result.exit_code == EXIT_OK and not renders
    state_only, table = _table(result.root)
    with_cameras, reference = _table(converted.root)
    assert not state_only.meta.camera_keys and with_cameras.meta.camera_keys
    assert set(state_only.meta.features) == set(with_cameras.meta.features) - set(
        with_cameras.meta.camera_keys
    )
    for key in state_only.meta.features:
        if key in ("index", "timestamp", "frame_index", "episode_index", "task_index"):
            continue
        np.testing.assert_array_equal(np.stack(table[key]), np.stack(reference[key]), err_msg=key)


def test_gamma_percentile_options_set_the_bounds_at_those_percentiles_of_the_commanded_apertures(
    lift_demos, tmp_path
):
    from lerobot_index.intent import IntentCalibration, get_hand_model

    result = convert(
        [lift_demos],
        options(
            tmp_path / "p20", cameras={}, camera_fovy={}, gamma_low_percentile=20, gamma_high_percentile=90
        ),
    )
    assert result.exit_code == EXIT_OK
    _, table = _table(result.root)
    action = np.stack(table["action"]).astype(np.float64)
    aperture = get_hand_model("fdh6").aperture(action[:, 6:12], "signed")
    d_min, d_max = np.percentile(aperture, 20), np.percentile(aperture, 90)
    bounds = IntentCalibration.load(result.root).bounds_for("lift the red cube")
    np.testing.assert_allclose([bounds.d_min, bounds.d_max], [d_min, d_max], rtol=1e-6)
    expected = np.clip((d_max - aperture) / (d_max - d_min), 0.0, 1.0)
    np.testing.assert_allclose(np.stack(table["index.gamma"]).reshape(-1), expected, atol=1e-5)
    assert (expected == 1.0).mean() > 0.15  # the fifth of frames closest to the grasp all read as γ = 1


def test_a_conversion_stopped_in_planning_leaves_nothing_for_the_next_one(lift_demos, tmp_path):
    """A conversion that stops before writing (here: its episode selection matches no demo) must not hand
    its readers, built for its cameras, to the next conversion of the same file in this process."""
    import pytest

    with pytest.raises(UserError, match="nothing to convert"):
        convert([lift_demos], options(tmp_path / "none", episodes=[99]))
    result = convert([lift_demos], options(tmp_path / "state", cameras={}, camera_fovy={}))
    assert result.exit_code == EXIT_OK and result.episodes == 2


def test_a_state_only_env_gives_the_camera_envs_funnel_on_a_replayed_demo(converted, lift_demos):
    import h5py

    from lerobot_index.envs.gym_env import RobosuiteDexEnv

    with h5py.File(lift_demos) as f:
        seed = int(f["data/demo_1"].attrs["index_seed"])
    _, table = _table(converted.root)
    actions = np.stack(table["action"])[np.asarray(table["episode_index"]) == 0]
    runs = {}
    for use_cameras in (True, False):
        env = RobosuiteDexEnv("Lift", image_size=32, use_cameras=use_cameras, episode_length=len(actions))
        obs, _ = env.reset(seed=seed)
        assert ("pixels" in obs) == use_cameras
        infos = []
        for action in actions:
            obs, _, terminated, truncated, info = env.step(action)
            infos.append(info)
            if terminated or truncated:
                break
        env.close()
        runs[use_cameras] = infos
    assert len(runs[True]) == len(runs[False])
    for with_cameras, state_only in zip(runs[True], runs[False], strict=True):
        assert with_cameras.keys() == state_only.keys()
        for key, value in with_cameras.items():
            np.testing.assert_equal(state_only[key], value, err_msg=key)
    funnel = runs[False][-1]["episode_funnel"]
    assert funnel["first_reach_step"] is not None  # the replayed demo reaches the cube in both
