"""Wrong input and settings end in one line, `error: <what> (<where>); <what to do>`, before any work, with
a non-zero exit and nothing left behind that blocks the corrected rerun; `--debug` shows the traceback."""

from __future__ import annotations

import fcntl
import os
import shutil

import pytest
import torch

from lerobot_index.cli import main
from lerobot_index.errors import UserError


def _error(capsys, argv: list[str]) -> str:
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    assert "Traceback" not in err[0]
    return err[0]


def _eval(policy, out, *flags: str) -> list[str]:
    return ["eval", "--policy-path", str(policy), "--output-dir", str(out), *flags]


def _convert(inputs: list, root, *flags: str) -> list[str]:
    return ["convert", *map(str, inputs), "--repo-id", "local/x", "--root", str(root), *flags]


def test_a_missing_input_names_it(capsys, tmp_path):
    assert "does not exist" in _error(capsys, _convert([tmp_path / "nope.hdf5"], tmp_path / "ds"))


def test_an_empty_glob_names_it(capsys, tmp_path):
    assert "matches nothing" in _error(capsys, _convert([f"{tmp_path}/*.hdf5"], tmp_path / "ds"))


def test_a_bad_image_size_is_refused_before_anything_is_written(capsys, tmp_path, lift_demos):
    root = tmp_path / "ds"
    line = _error(capsys, _convert([lift_demos], root, "--image-size", "0"))
    assert "image size 0" in line and "--image-size" in line
    assert not root.exists() and not list(tmp_path.iterdir())
    # the corrected command then runs
    assert main(_convert([lift_demos], root, "--image-size", "16", "--cameras", "global=agentview")) == 0


def test_an_unknown_hand_is_refused(capsys, tmp_path, lift_demos):
    line = _error(capsys, _convert([lift_demos], tmp_path / "ds", "--hand", "shadow"))
    assert "unknown hand 'shadow'" in line and "fdh6" in line


def test_gamma_percentiles_out_of_order_are_refused_before_anything_is_written(capsys, tmp_path, lift_demos):
    root = tmp_path / "ds"
    line = _error(
        capsys, _convert([lift_demos], root, "--gamma-low-percentile", "60", "--gamma-high-percentile", "40")
    )
    assert "γ percentiles 60 / 40" in line and "--gamma-low-percentile" in line
    assert not root.exists()


def test_an_existing_dataset_is_never_overwritten(capsys, tmp_path, converted, lift_demos):
    root = tmp_path / "ds"
    shutil.copytree(converted.root, root)
    assert "already holds a dataset" in _error(capsys, _convert([lift_demos], root))


def test_a_second_conversion_into_a_locked_root_is_refused(capsys, tmp_path, lift_demos):
    from lerobot_index.converters.convert import root_lock

    root = tmp_path / "ds"
    with root_lock(root):
        assert "another conversion is writing to" in _error(capsys, _convert([lift_demos], root))
    lock = tmp_path / ".ds.index_convert.lock"
    assert not lock.exists()
    with open(lock, "w") as handle:  # a lock file left by a killed run holds no lock: the next run goes on
        fcntl.flock(handle, fcntl.LOCK_SH)
        fcntl.flock(handle, fcntl.LOCK_UN)
    with root_lock(root):
        pass


def test_a_child_that_outlives_a_killed_conversion_does_not_hold_its_root(tmp_path):
    """datatrove's manager process is forked while the lock is held and outlives a SIGKILLed conversion."""
    import signal
    import subprocess
    import sys

    from lerobot_index.converters.convert import root_lock

    root = tmp_path / "ds"
    script = (
        "import os, time\n"
        "from pathlib import Path\n"
        "from lerobot_index.converters.convert import root_lock\n"
        f"with root_lock(Path({str(root)!r})):\n"
        "    child = os.fork()\n"
        "    if child == 0:\n"
        "        time.sleep(120)\n"
        "        os._exit(0)\n"
        "    print(child, flush=True)\n"
        "    time.sleep(120)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    child = int(proc.stdout.readline())
    try:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        os.kill(child, 0)  # still alive, with the lock file open
        with root_lock(root):
            pass
    finally:
        os.kill(child, signal.SIGKILL)


def test_the_same_recording_under_two_names_is_converted_once(tmp_path, lift_demos):
    from lerobot_index.converters.convert import EXIT_SKIPPED, convert

    from tests.converters.conftest import options

    twin = tmp_path / "twin.hdf5"
    shutil.copy(lift_demos, twin)
    result = convert([lift_demos, twin], options(tmp_path / "ds", cameras={"global": "agentview"}))
    assert result.exit_code == EXIT_SKIPPED and result.episodes == 2
    [problem] = result.skipped
    assert problem.file == str(twin) and "same content as" in problem.reason and "sha256" in problem.reason


def test_eval_of_a_missing_checkpoint_says_what_a_checkpoint_is(capsys, tmp_path):
    line = _error(capsys, _eval(tmp_path / "nope", tmp_path))
    assert "no policy checkpoint at" in line and "pretrained_model" in line


@pytest.mark.parametrize(("flag", "value"), [("--n-episodes", "0"), ("--episode-length", "0")])
def test_eval_refuses_an_empty_evaluation(capsys, tmp_path, flag, value):
    from tests.policy.factories import small_config

    small_config().save_pretrained(tmp_path / "policy")
    line = _error(
        capsys,
        ["eval", "--policy-path", str(tmp_path / "policy"), "--output-dir", str(tmp_path), flag, value],
    )
    assert flag in line


def test_eval_refuses_another_hand_than_the_policy_was_trained_for(capsys, tmp_path):
    from tests.policy.factories import small_config

    small_config(hand="fdh6").save_pretrained(tmp_path / "policy")
    argv = [
        "eval",
        "--policy-path",
        str(tmp_path / "policy"),
        "--output-dir",
        str(tmp_path),
        "--hand",
        "inspire",
    ]
    line = _error(capsys, argv)
    assert "trained for the fdh6 hand" in line and "--allow-other-hand" in line


def test_debug_shows_the_traceback(tmp_path):
    with pytest.raises(FileNotFoundError):
        main(["--debug", *_convert([tmp_path / "nope.hdf5"], tmp_path / "ds")])


def test_the_env_config_refuses_settings_that_would_run_wrong():
    from lerobot_index.envs.configs import RobosuiteDexEnvConfig

    with pytest.raises(UserError, match=r"episode_length=0 must be positive \(--env.episode_length\)"):
        RobosuiteDexEnvConfig(episode_length=0)
    with pytest.raises(UserError, match=r"unknown task 'Wipe'"):
        RobosuiteDexEnvConfig(task="Wipe")
    with pytest.raises(UserError, match=r"image_size=0"):
        RobosuiteDexEnvConfig(image_size=0)


def test_a_policy_refuses_camera_frames_of_another_size():
    from tests.policy.factories import observation, small_policy

    policy = small_policy().eval()
    batch = observation()
    batch["observation.images.global"] = torch.rand(2, 3, 64, 64)
    with pytest.raises(UserError, match=r"trained on \(3, 32, 32\).*--env.image_size=32"):
        policy.select_action(batch)


def test_training_refuses_a_dataset_calibrated_for_another_hand():
    from types import SimpleNamespace

    from lerobot_index.intent import IntentBounds, IntentCalibration
    from lerobot_index.processor_index import make_index_pre_post_processors
    from tests.policy.factories import small_config

    calibration = IntentCalibration("inspire", "gr1_inspire", {"*": IntentBounds(0.02, 0.1)}, "test")
    gamma = {"dtype": "float32", "shape": (1,), "names": ["gamma"], "info": calibration.feature_info()}
    meta = SimpleNamespace(root="data/inspire_lift", features={"index.gamma": gamma})
    with pytest.raises(UserError, match=r"calibrated for the inspire hand.*--policy.hand=inspire"):
        make_index_pre_post_processors(small_config(hand="fdh6"), dataset_meta=meta)


def test_a_root_that_cannot_be_written_names_the_path(capsys, tmp_path, lift_demos, monkeypatch):
    from pathlib import Path

    def refuse(self, *args, **kwargs):  # what a read-only parent folder does (this machine runs as root)
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "mkdir", refuse)
    line = _error(capsys, _convert([lift_demos], tmp_path / "ds"))
    assert line.startswith("error: Permission denied") and str(tmp_path) in line
