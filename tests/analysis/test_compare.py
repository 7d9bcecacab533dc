"""`lerobot-index compare`: the tiny configuration end to end (collect, convert, lerobot-train, eval, the γ̂
sweep, the results table), a rerun that skips what is finished, and the plans of the shipped configs."""

import json
import time

import pytest

from lerobot_index.analysis.compare import CompareConfig, Comparison, resolve_config_path
from lerobot_index.analysis.compare.config import preset_type
from lerobot_index.analysis.funnel_report import load_episodes
from lerobot_index.cli import main
from lerobot_index.steps import read_record

TINY = "compare_tiny"
PAPER_VARIANTS = {
    "index_full_stage1",
    "index_full_stage2",
    "index_native",
    "index_no_gamma_stage1",
    "index_no_gamma_stage2",
    "index_mlp_hand_stage2",
    "index_vision_only_stage2",
    "index_direct_projection",
    "index_coupled",
    "act_baseline",
    "diffusion_baseline",
}


def _markers(out):
    return {str(p.relative_to(out)): p.stat().st_mtime_ns for p in out.rglob(".done")}


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    assert main(["compare", TINY, "--output-dir", str(out), "--results-dir", str(out / "store")]) == 0
    return out


@pytest.fixture(scope="module")
def from_store(compared, tmp_path_factory):
    """The comparison continued on a fresh machine that has only the results store."""
    out = tmp_path_factory.mktemp("compare_elsewhere")
    assert main(["compare", TINY, "--output-dir", str(out), "--results-dir", str(compared / "store")]) == 0
    return out


@pytest.fixture(scope="module")
def rerun(compared):
    """A second run after the sweep's marker was removed (as if it had been killed after its offsets were
    evaluated): (markers before, markers after, seconds)."""
    (compared / "sweep_gamma" / ".done").unlink()
    before = _markers(compared)
    start = time.perf_counter()
    assert main(["compare", TINY, "--output-dir", str(compared)]) == 0
    return before, _markers(compared), time.perf_counter() - start


@pytest.fixture(scope="module")
def config():
    return CompareConfig.load(TINY)


@pytest.mark.slow
def test_every_run_has_an_eval_record_and_run_jsons(compared, config):
    for name, run in config.runs.items():
        stages = ["eval", "train_stage1"] if run.stage1 else ["eval"]
        stages += ["train_stage2"] if run.stage2 else []
        for stage in stages:
            record = json.loads((compared / "runs" / name / stage / "run.json").read_text())
            assert record["status"] == "done" and record["wall_s"] > 0
            assert record["commands"] and record["git"]["commit"]
        assert (compared / "runs" / name / "eval" / "episodes.json").is_file()


@pytest.mark.slow
def test_training_run_json_holds_the_resolved_lerobot_config(compared, config):
    for name, run in ((n, r) for n, r in config.runs.items() if r.trains):
        record = json.loads((compared / "runs" / name / "train_stage1" / "run.json").read_text())
        assert record["config"]["steps"] == config.stage_steps(run, 1)
        assert (
            record["config"]["policy"]["type"]
            == json.loads((resolve_config_path(TINY).parent / f"{run.stage1}.json").read_text())["policy"][
                "type"
            ]
        )


@pytest.mark.slow
def test_stage2_starts_from_the_stage1_checkpoint_of_its_run(compared, config):
    for name, run in config.runs.items():
        if run.stage2:
            record = json.loads((compared / "runs" / name / "train_stage2" / "run.json").read_text())
            source = compared / "runs" / (run.stage1_from or name) / "train_stage1" / "train" / "checkpoints"
            # the EMA weights of Stage 1 (compare_tiny averages), as lerobot-train saved them
            assert config.ema is not None and record["config"]["ema"]["type"] == config.ema["type"]
            assert record["config"]["policy"]["stage1_checkpoint"] == str(
                source / "last" / "pretrained_model_ema"
            )


@pytest.mark.slow
def test_results_table_counts_equal_the_per_episode_records_pooled_over_training_seeds(compared, config):
    results = json.loads((compared / "results.json").read_text())
    table = results["table"]
    labels = {run.label for run in config.runs.values()}
    assert results["training_seeds"] == {"InDex (tiny)": [0], "InDex (tiny, DDIM-3)": [0], "ACT": [0, 1]}
    for label in labels:
        runs = [name for name, run in config.runs.items() if run.label == label]
        episodes = [e for name in runs for e in load_episodes(compared / "runs" / name / "eval")]
        for task in config.task_names:
            counts = table[label]["tasks"][task]["counts"]
            mine = [e["funnel"] for e in episodes if e["task"] == task]
            assert counts["episodes"] == len(mine) == config.eval_episodes * len(runs)
            for event, key in (("reach", "reached"), ("grasp", "grasped"), ("task", "succeeded")):
                assert counts[event] == sum(bool(f[key]) for f in mine)
    markdown = (compared / "results.md").read_text()
    assert all(f"| {label} |" in markdown for label in labels)
    assert (compared / "funnel.png").stat().st_size > 1000


@pytest.mark.slow
def test_grasped_failures_split_into_released_and_held_add_up_to_the_funnel(compared):
    results = json.loads((compared / "results.json").read_text())
    for label, row in results["table"].items():
        for task, funnel in row["tasks"].items():
            outcomes = results["after_grasp"][label]["tasks"][task]
            counts = funnel["counts"]
            assert outcomes["grasped"] == counts["grasp"]
            assert outcomes["released"] + outcomes["held"] == counts["grasp"] - counts["grasp_and_task"]
    assert "## After the grasp" in (compared / "results.md").read_text()


@pytest.mark.slow
def test_every_method_is_compared_with_the_first_run_over_its_training_seeds(compared, config):
    results = json.loads((compared / "results.json").read_text())
    bootstrap, table = results["bootstrap"], results["table"]
    assert bootstrap["reference"] == config.runs["index_full"].label
    assert bootstrap["training_seeds"] == {label: len(s) for label, s in results["training_seeds"].items()}
    for label, differences in bootstrap["differences"].items():
        expected = table[label]["average"]["SR_task"] - table[bootstrap["reference"]]["average"]["SR_task"]
        assert differences["SR_task (average)"]["value"] == pytest.approx(expected, abs=1e-4)
    assert "## Seeds, episodes and differences" in (compared / "results.md").read_text()


@pytest.mark.slow
def test_each_claim_of_the_config_is_checked_on_the_table_s_difference(compared, config):
    results = json.loads((compared / "results.json").read_text())
    table = results["table"]
    assert [(c["better"], c["worse"]) for c in results["claims"]] == [
        (c.better, c.worse) for c in config.claims
    ]
    for claim in results["claims"]:
        expected = table[claim["better"]]["average"]["SR_task"] - table[claim["worse"]]["average"]["SR_task"]
        assert claim["difference"]["value"] == pytest.approx(expected, abs=1e-4)
        assert claim["verdict"] in ("holds", "reversed", "not resolved")
    assert "## The paper's claims" in (compared / "results.md").read_text()


@pytest.mark.slow
def test_each_run_trains_with_its_own_seed(compared, config):
    for name in (name for name, run in config.runs.items() if run.trains):
        record = json.loads((compared / "runs" / name / "train_stage1" / "run.json").read_text())
        assert record["config"]["seed"] == config.run_seed(name)


@pytest.mark.slow
def test_every_run_evaluated_the_same_episode_seeds(compared, config):
    seeds = {
        name: [(e["task"], e["seed"]) for e in load_episodes(compared / "runs" / name / "eval")]
        for name in config.runs
    }
    expected = [(t, config.eval_seed + i) for t in config.task_names for i in range(config.eval_episodes)]
    assert all(s == expected for s in seeds.values()), seeds


@pytest.mark.slow
def test_an_eval_only_run_evaluates_its_source_checkpoint_with_its_overrides_and_trains_nothing(
    compared, config
):
    name, run = next((n, r) for n, r in config.runs.items() if r.eval_of)
    assert sorted(p.name for p in (compared / "runs" / name).iterdir()) == ["eval"]
    command = read_record(compared / "runs" / name / "eval")["commands"][0]
    chosen = read_record(compared / "runs" / run.eval_of / "select")["summary"]["checkpoint"]
    assert f"--policy-path={chosen}" in command
    settings = json.loads((compared / "runs" / name / "eval" / "funnel.json").read_text())["settings"]
    assert settings["policy_overrides"] == run.eval_overrides
    source_settings = json.loads((compared / "runs" / run.eval_of / "eval" / "funnel.json").read_text())
    assert source_settings["settings"]["policy_overrides"] == {}


@pytest.mark.slow
def test_each_trained_run_is_evaluated_with_the_checkpoint_its_validation_rollouts_chose(compared, config):
    for name in (n for n, r in config.runs.items() if r.trains):
        select = read_record(compared / "runs" / name / "select")
        assert select["config"]["seed"] == config.validation_seed != config.eval_seed
        for step_id, n in select["summary"]["task_successes"].items():
            funnel = json.loads((compared / "runs" / name / "select" / step_id / "funnel.json").read_text())
            counts = funnel["pooled"]["counts"]
            assert counts["task"] == n and counts["episodes"] == config.validation_episodes * len(
                config.tasks
            )
        command = read_record(compared / "runs" / name / "eval")["commands"][0]
        assert f"--policy-path={select['summary']['checkpoint']}" in command
        results = json.loads((compared / "results.json").read_text())
        assert results["checkpoints"][name]["step"] == select["summary"]["chosen"]


@pytest.mark.slow
def test_sweep_evaluates_the_full_model_at_every_offset(compared, config):
    sweep = json.loads((compared / "sweep_gamma" / "sweep.json").read_text())
    assert sweep["offsets"] == config.sweep_offsets
    for task in config.task_names:
        assert [sweep["tasks"][task][str(k)]["counts"]["episodes"] for k in config.sweep_offsets] == [
            config.sweep_episodes
        ] * len(config.sweep_offsets)
    shifted = json.loads((compared / "results.json").read_text())["sweep_gamma_bootstrap"]["differences"][
        "+6"
    ]
    for task in config.task_names:
        expected = sweep["tasks"][task]["6"]["SR_task"] - sweep["tasks"][task]["0"]["SR_task"]
        assert shifted[f"SR_task {task}"]["value"] == pytest.approx(expected, abs=1e-4)
    record = json.loads((compared / "sweep_gamma" / "run.json").read_text())
    assert f"--policy-path={compared / 'runs' / config.sweep_run}" in " ".join(record["commands"][0])


@pytest.mark.slow
def test_rerun_redoes_only_the_unfinished_step(rerun):
    before, after, _ = rerun
    redone = {k for k in after if before.get(k) != after[k]}
    assert redone == {"sweep_gamma/.done"}


@pytest.mark.slow
def test_rerun_of_finished_steps_trains_nothing(rerun):
    *_, seconds = rerun
    assert seconds < 120  # the sweep keeps its evaluated offset; any training or eval would add minutes


@pytest.mark.slow
def test_a_fresh_machine_with_the_results_store_reports_the_same_table(compared, from_store):
    table = json.loads((from_store / "results.json").read_text())["table"]
    assert table == json.loads((compared / "results.json").read_text())["table"]


@pytest.mark.slow
def test_a_fresh_machine_with_the_results_store_trains_and_collects_nothing(from_store):
    assert not list(from_store.rglob("train")) and not list(from_store.rglob("*.hdf5"))


@pytest.mark.parametrize("name", [TINY, "compare_default", "compare_state"])
def test_shipped_config_plans_every_step_with_existing_presets(tmp_path, name):
    cfg = CompareConfig.load(name)  # validates presets and stage1_from order
    comparison = Comparison(cfg, tmp_path)
    folders = [s.folder for s in comparison.steps()]
    assert folders[: len(cfg.tasks) + 1] == [f"data/collect_{t}" for t in cfg.task_names] + ["data/convert"]
    for run_name, run in cfg.runs.items():
        assert f"runs/{run_name}/eval" in folders
        for stage in ((1, 2) if run.stage2 else (1,)) if run.trains else ():
            if stage == 1 and run.stage1_from:
                continue
            flags = comparison.train_flags(run_name, stage)
            assert f"--batch_size={cfg.batch_size}" in flags and f"--seed={cfg.run_seed(run_name)}" in flags
            if stage == 2:  # its own Stage 1, or the one it shares
                source = tmp_path / "runs" / (run.stage1_from or run_name) / "train_stage1" / "train"
                model = "pretrained_model_ema" if cfg.ema else "pretrained_model"
                assert f"--policy.stage1_checkpoint={source}/checkpoints/last/{model}" in flags


def test_default_config_compares_every_paper_variant_on_two_tasks_with_50_episodes():
    cfg = CompareConfig.load("compare_default")
    presets = {p for run in cfg.runs.values() for p in (run.stage1, run.stage2) if p}
    assert presets == PAPER_VARIANTS
    assert len(cfg.tasks) >= 2 and "Lift" in cfg.task_names
    assert cfg.eval_episodes >= 50
    assert cfg.sweep_run is not None and cfg.runs[cfg.sweep_run].stage1 == "index_full_stage1"


def test_state_config_compares_every_variant_on_four_tasks_with_seeds_where_the_paper_claims_sit():
    cfg = CompareConfig.load("compare_state")
    presets = {p for run in cfg.runs.values() for p in (run.stage1, run.stage2) if p}
    assert presets == PAPER_VARIANTS
    assert set(cfg.task_names) == {"Lift", "Stack", "PickPlaceCan", "NutAssemblyRound"}
    assert all(t.demos >= 100 for t in cfg.tasks) and cfg.eval_episodes >= 50
    assert not cfg.use_cameras and cfg.environment_state == "task"
    seeds: dict[str, set[int]] = {}
    for name in cfg.runs:
        seeds.setdefault(cfg.runs[name].label, set()).add(cfg.run_seed(name))
    three = {"InDex (tiny)", "InDex (tiny), DDPM-100", "Native", "Coupled", "ACT", "Diffusion Policy"}
    assert {label for label, s in seeds.items() if len(s) == 3} == three
    assert all(len(s) == 1 for label, s in seeds.items() if label not in three)
    assert cfg.sweep_run == "index_full" and cfg.sweep_tasks is None  # the sweep on all four tasks
    assert cfg.validation_episodes >= 10  # checkpoints are chosen on held-out seeds, never the test seeds
    for run in (r for r in cfg.runs.values() if r.trains):  # evenly spaced candidates, no near-duplicate
        assert all(cfg.stage_steps(run, s) % cfg.checkpoints == 0 for s in (1, 2))


def test_one_stage_runs_get_as_many_updates_as_two_stage_runs():
    cfg = CompareConfig.load("compare_default")
    full = cfg.runs[cfg.sweep_run]
    two_stage = cfg.stage_steps(full, 1) + cfg.stage_steps(full, 2)
    for name, run in cfg.runs.items():
        if run.single_stage and not run.steps_stage1:
            assert cfg.stage_steps(run, 1) == two_stage, name


def test_sweep_runs_only_on_the_configured_sweep_tasks(tmp_path):
    data = json.loads(resolve_config_path("compare_default").read_text())
    cfg = CompareConfig.from_dict({**data, "sweep_tasks": ["Lift"]})
    command = Comparison(cfg, tmp_path).sweep_command(tmp_path / "sweep_gamma")
    assert [flag for flag in command if flag.startswith("--tasks=")] == ["--tasks=Lift"]


def test_sweep_tasks_outside_the_configuration_are_refused():
    data = json.loads(resolve_config_path("compare_default").read_text())
    with pytest.raises(ValueError, match="PickPlaceCan"):
        CompareConfig.from_dict({**data, "sweep_tasks": ["Lift", "PickPlaceCan"]})


def test_a_multi_task_config_refuses_robosuite_s_task_specific_object_state():
    data = json.loads(resolve_config_path("compare_default").read_text())
    assert len(data["tasks"]) > 1
    with pytest.raises(ValueError, match=r'environment_state="object".*"task"'):
        CompareConfig.from_dict({**data, "environment_state": "object"})


def test_default_config_trains_every_run_on_the_task_agnostic_state_of_both_tasks():
    assert CompareConfig.load("compare_default").environment_state == "task"


def test_two_runs_of_one_label_with_the_same_seed_are_refused():
    data = json.loads(resolve_config_path(TINY).read_text())
    runs = {**data["runs"], "act_again": {"label": "ACT", "stage1": "act_baseline", "seed": 1}}
    with pytest.raises(ValueError, match="training seed 1"):
        CompareConfig.from_dict({**data, "runs": runs})


def test_the_state_track_converts_without_cameras_and_needs_the_object_pose(tmp_path):
    data = json.loads(resolve_config_path(TINY).read_text())
    with pytest.raises(ValueError, match="environment_state"):
        CompareConfig.from_dict({**data, "use_cameras": False})
    cfg = CompareConfig.from_dict({**data, "use_cameras": False, "environment_state": "object"})
    options = Comparison(cfg, tmp_path).convert_options()
    assert options.cameras == {} and options.environment_state == "object"
    assert Comparison(CompareConfig.load(TINY), tmp_path).convert_options().cameras


def test_the_gamma_percentiles_reach_the_conversion_and_out_of_order_ones_are_refused(tmp_path):
    data = json.loads(resolve_config_path(TINY).read_text())
    cfg = CompareConfig.from_dict({**data, "gamma_low_percentile": 15.0, "gamma_high_percentile": 97.0})
    options = Comparison(cfg, tmp_path).convert_options()
    assert (options.gamma_low_percentile, options.gamma_high_percentile) == (15.0, 97.0)
    with pytest.raises(ValueError, match="gamma_low_percentile"):
        CompareConfig.from_dict({**data, "gamma_low_percentile": 60.0, "gamma_high_percentile": 40.0})


def test_index_cosine_per_stage_decays_each_index_stage_over_its_own_updates(tmp_path):
    data = json.loads(resolve_config_path(TINY).read_text())
    cfg = CompareConfig.from_dict({**data, "index_cosine_per_stage": True})
    comparison = Comparison(cfg, tmp_path)
    checked = set()
    for name, run in cfg.runs.items():
        for stage, preset in ((1, run.stage1), (2, run.stage2)):
            if preset is None:
                continue
            decay = [f for f in comparison.train_flags(name, stage) if "scheduler_decay_steps" in f]
            expected = [f"--policy.scheduler_decay_steps={cfg.stage_steps(run, stage)}"]
            assert decay == (expected if preset_type(preset) == "index" else []), (name, stage)
            checked.add(preset_type(preset))
    assert {"index", "act"} <= checked  # both kinds of stage were looked at


def test_the_state_config_evaluates_every_index_seed_again_with_a_ddpm_100_decoder(tmp_path):
    cfg = CompareConfig.load("compare_state")
    comparison = Comparison(cfg, tmp_path)
    sources = {run.eval_of for run in cfg.runs.values() if run.eval_of}
    assert sources == {n for n, r in cfg.runs.items() if r.label == "InDex (tiny)"}
    assert cfg.policy_overrides["index"]["noise_scheduler"] == "DDIM"
    for name, run in cfg.runs.items():
        if run.eval_of:
            assert cfg.run_seed(name) == cfg.run_seed(run.eval_of)
            assert comparison.select_step(name) == comparison.select_step(run.eval_of)  # its checkpoint
            (tmp_path / comparison.select_step(name)).mkdir(parents=True, exist_ok=True)
            chosen = {"summary": {"chosen": "040000"}}
            (tmp_path / comparison.select_step(name) / "run.json").write_text(json.dumps(chosen))
            command = comparison.eval_command(name, tmp_path / "eval")
            assert "--policy-overrides=noise_scheduler=DDPM,num_inference_steps=100" in command


def test_an_eval_only_run_plans_its_source_training_and_no_training_of_its_own(tmp_path):
    comparison = Comparison(CompareConfig.load(TINY), tmp_path)
    _, to_run = comparison.plan(["index_full_ddim3"])
    assert [s.folder for s in to_run] == [
        "data/collect_Lift",
        "data/convert",
        "runs/index_full/train_stage1",
        "runs/index_full/train_stage2",
        "runs/index_full/select",
        "runs/index_full_ddim3/eval",
    ]


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ({"eval_of": "act"}, "earlier run that trains"),
        ({"eval_of": "missing"}, "earlier run that trains"),
        ({"eval_of": "index_full", "stage1": "act_baseline"}, "trains nothing"),
        ({"eval_of": "index_full", "overrides": {"lr": 1.0}}, "trains nothing"),
        ({"eval_of": "index_full", "seed": 5}, "its seed is that of 'index_full'"),
    ],
)
def test_eval_only_runs_that_could_not_evaluate_a_trained_checkpoint_as_given_are_refused(spec, message):
    data = json.loads(resolve_config_path(TINY).read_text())
    runs = dict(data["runs"])
    runs = {"index_full": runs["index_full"], "again": {"label": "again", **spec}, "act": runs["act"]}
    with pytest.raises(ValueError, match=message):
        CompareConfig.from_dict({**data, "runs": runs})


def test_the_sweep_must_name_a_run_that_trains():
    data = json.loads(resolve_config_path(TINY).read_text())
    with pytest.raises(ValueError, match="sweep_run='index_full_ddim3'"):
        CompareConfig.from_dict({**data, "sweep_run": "index_full_ddim3"})


def _validated(tmp_path, successes: dict[str, int]) -> tuple[Comparison, dict]:
    """compare_tiny with validation, its `index_full` Stage 2 holding these checkpoints whose validation
    rollouts are on disk with these task successes; returns the comparison and the select step's record."""
    data = json.loads(resolve_config_path(TINY).read_text())
    comparison = Comparison(CompareConfig.from_dict({**data, "validation_episodes": 3}), tmp_path)
    saved = tmp_path / "runs" / "index_full" / "train_stage2" / "train" / "checkpoints"
    select = tmp_path / comparison.select_step("index_full")
    for step_id, n in successes.items():
        comparison.weights(saved / step_id).mkdir(parents=True)
        (select / step_id).mkdir(parents=True)
        (select / step_id / "funnel.json").write_text(json.dumps({"pooled": {"counts": {"task": n}}}))
    (saved / "last").symlink_to(saved / max(successes))
    record = comparison._select("index_full", select)
    (select / "run.json").write_text(json.dumps(record))
    return comparison, record


@pytest.mark.parametrize(
    ("successes", "chosen"),
    [
        ({"000002": 3, "000004": 2, "000006": 1}, "000002"),
        ({"000002": 2, "000004": 3, "000006": 3}, "000006"),
    ],
)
def test_validation_chooses_the_checkpoint_with_the_most_task_successes_the_later_on_a_tie(
    tmp_path, successes, chosen
):
    comparison, record = _validated(tmp_path, successes)
    assert record["summary"]["task_successes"] == successes and record["summary"]["chosen"] == chosen
    expected = tmp_path / "runs/index_full/train_stage2/train/checkpoints" / chosen / "pretrained_model_ema"
    for run in ("index_full", "index_full_ddim3"):  # the eval-only run evaluates the same checkpoint
        assert comparison.policy_checkpoint(run) == expected
        assert f"--policy-path={expected}" in comparison.eval_command(run, tmp_path / "eval")
    assert f"--policy-path={expected}" in comparison.sweep_command(tmp_path / "sweep")
    for command in record["commands"]:  # on the validation seeds, never the eval seeds
        assert "--seed=2000" in command and "--n-episodes=3" in command


def test_with_validation_every_eval_and_the_sweep_wait_for_the_choice_of_their_checkpoint(tmp_path):
    data = json.loads(resolve_config_path(TINY).read_text())
    comparison = Comparison(CompareConfig.from_dict({**data, "validation_episodes": 3}), tmp_path)
    _, to_run = comparison.plan(["index_full_ddim3"])
    assert [s.folder for s in to_run][-3:] == [
        "runs/index_full/train_stage2",
        "runs/index_full/select",
        "runs/index_full_ddim3/eval",
    ]
    needs = {s.folder: s.needs for s in comparison.steps()}
    assert "runs/index_full/select" in needs["sweep_gamma"] and "runs/act/select" in needs["runs/act/eval"]
    assert "runs/index_full_ddim3/select" not in needs


def test_validation_seeds_that_overlap_the_eval_seeds_are_refused():
    data = json.loads(resolve_config_path(TINY).read_text())
    with pytest.raises(ValueError, match="overlap the eval seeds"):
        CompareConfig.from_dict({**data, "validation_episodes": 5, "validation_seed": data["eval_seed"] - 2})


def test_with_ema_every_stage_averages_and_stage2_starts_from_the_averaged_stage1(tmp_path):
    data = json.loads(resolve_config_path(TINY).read_text())
    for ema, model in (
        ({"type": "constant", "decay": 0.99}, "pretrained_model_ema"),
        (None, "pretrained_model"),
    ):
        comparison = Comparison(CompareConfig.from_dict({**data, "ema": ema}), tmp_path)
        for name, stage in (("index_full", 1), ("index_full", 2), ("act", 1)):
            flags = comparison.train_flags(name, stage)
            assert [f for f in flags if f.startswith("--ema.")] == (
                ["--ema.type=constant", "--ema.decay=0.99"] if ema else []
            )
        stage1 = [f for f in comparison.train_flags("index_full", 2) if "stage1_checkpoint" in f]
        assert stage1 == [f"--policy.stage1_checkpoint={comparison.stage1_checkpoint('index_full')}"]
        assert comparison.stage1_checkpoint("index_full").name == model


@pytest.mark.parametrize(
    ("ema", "message"),
    [
        ({}, "give its type"),
        ({"type": "warmup", "decay": 0.9}, "decay"),
        ({"type": "constant", "decay": 2}, "decay"),
    ],
)
def test_an_ema_lerobot_train_would_refuse_is_refused_before_anything_runs(ema, message):
    data = json.loads(resolve_config_path(TINY).read_text())
    with pytest.raises(ValueError, match=message):
        CompareConfig.from_dict({**data, "ema": ema})
