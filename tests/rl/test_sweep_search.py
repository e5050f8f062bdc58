"""A search that starts from a committed YAML (sarf_gym.rl.sweep: --yaml, --batched, --evaluate-yaml)."""

import json
from pathlib import Path

import pytest
from test_cluster import in_namespace, load_agent, needs_namespace

from sarf_gym.rl.sweep import (
    SEARCH_SPACES,
    build_parser,
    main,
    searched_values,
    spec_from_args,
    sweep_name,
    tuning_entry,
    yaml_point,
)
from sarf_gym.rl.training import load_hyperparams


def test_the_yaml_point_is_what_each_tracking_yaml_trains_with():
    td3 = yaml_point("td3", "td3-tracking")
    assert set(td3) == set(SEARCH_SPACES["td3"])
    # the committed label trains the search's best trial (its YAML gives every searched value)
    summary = json.loads((Path(__file__).parents[2] / "agents" / "models" / "sweeps" / "tracking-td3.json").read_text())
    assert td3 == summary["best"]["search"]
    assert td3 == {
        "learning_rate": 0.0004626362841475585,
        "gamma": 0.99,
        "noise_std": 0.2,
        "tau": 0.01,
        "target_policy_noise": 0.2,
        "policy_kwargs": "dict(net_arch=[256, 256])",
    }
    sac = load_hyperparams("sac-tracking")
    assert yaml_point("sac", "sac-tracking") == {k: sac[k] for k in SEARCH_SPACES["sac"]}


def test_a_yaml_outside_the_search_space_is_refused_naming_the_value(tmp_path):
    path = tmp_path / "wide.yml"
    path.write_text("ScaraRRP-v0:\n  n_timesteps: 100\n  gamma: 0.5\n")
    with pytest.raises(ValueError, match=r"wide.yml trains ppo with gamma=0.5, outside the search space choice"):
        yaml_point("ppo", str(path))
    bare = searched_values("td3", {})
    assert bare["noise_std"] == 0.1 and bare["tau"] == 0.005  # train's default; TD3's constructor's
    bare.pop("policy_kwargs")  # absent from a bare YAML (None): outside the space, which yaml_point refuses


def test_the_search_command_trains_the_yaml_batched_and_evaluates_it_first():
    args = build_parser("sarf-sweep").parse_args(
        [
            "search",
            "--algo",
            "sac",
            "--yaml",
            "sac-tracking",
            "--batched",
            "--evaluate-yaml",
            "--trials",
            "5",
            "--timesteps",
            "1000",
        ]
    )
    spec = spec_from_args(args)
    (template,) = spec.trials
    assert template["scenario"] == "randomised"  # the YAML's training scenario
    assert template["label"] == "sac-tracking-search"
    assert template["options"] == {"yaml": "sac-tracking", "batched": True, "timesteps": 1000}
    assert spec.points_to_evaluate == [yaml_point("sac", "sac-tracking")]
    assert spec.budget() == {"sac": {"trials": 5, "agent_steps": 5000}}  # the YAML's point is one of the 5
    plain = spec_from_args(build_parser("sarf-sweep").parse_args(["search", "--algo", "sac"]))
    assert plain.points_to_evaluate == [] and plain.trials[0]["scenario"] == "paper-disturbed"
    assert sweep_name(plain) != sweep_name(spec)


@needs_namespace
@pytest.mark.slow
def test_a_search_with_evaluate_yaml_trains_the_yaml_as_one_of_its_trials(tmp_path):
    seen = in_namespace("evaluate-yaml", tmp_path)
    assert seen["code"] == 0, seen["log"]
    summary = json.loads((tmp_path / "models" / "sweeps" / "yaml.json").read_text())
    point = yaml_point("ppo", "ppo-tracking")
    assert summary["points_to_evaluate"] == [point]
    searched = [{k: t["search"][k] for k in point} for t in summary["trials"]]
    assert searched.count(point) == 1 and len(searched) == 2
    for trial in summary["trials"]:
        agent = load_agent(Path(trial["model"]))
        assert agent.metadata["hyperparameters_file"] == "ppo-tracking.yml" and agent.metadata["batched_env"]
        assert agent.metadata["observation"]["tracking_features"]
        assert {k: agent.metadata["hyperparameters"][k] for k in point} == trial["search"]


def _summary(best_search: dict, other_search: dict, yaml="td3-tracking") -> dict:
    trial = {"status": "done", "options": {"yaml": yaml, "batched": True, "timesteps": 1000}}
    best = {**trial, "search": best_search, "objective": 0.002}
    return {
        "name": "s",
        "kind": "search",
        "objective": "o",
        "search_space": SEARCH_SPACES["td3"],
        "budget": {"td3": {"trials": 2, "agent_steps": 2000}},
        "best": best,
        "trials": [{**trial, "search": other_search, "objective": 0.3}, best],
    }


def test_the_tuning_entry_says_whether_the_label_trains_the_searchs_best(tmp_path):
    committed = yaml_point("td3", "td3-tracking")
    better = {**committed, "tau": 0.02}
    meta = {
        "algo": "td3",
        "label": "td3-tracking",
        "seed": 0,
        "hyperparameters_file": "td3-tracking.yml",
        "hyperparameters": load_hyperparams("td3-tracking"),
    }
    entry = tuning_entry(_summary(better, committed), meta, "sweeps/s.json")
    assert entry["trials"] == 2 and entry["agent_steps_per_trial"] == 1000 and entry["agent_steps_total"] == 2000
    assert not entry["config_is_search_best"] and entry["this_config_trial_objective"] == 0.3
    stopped = _summary(better, committed)
    stopped["trials"][0] = {**stopped["trials"][0], "status": "error"}  # a search stopped before it ended
    entry = tuning_entry(stopped, meta, "sweeps/s.json")
    assert entry["trials"] == 1 and entry["trials_planned"] == 2 and entry["agent_steps_total"] == 1000
    assert entry["this_config_trial_objective"] is None
    retrained = {**meta, "hyperparameters": {**meta["hyperparameters"], "tau": 0.02}}
    assert tuning_entry(_summary(better, committed), retrained, "sweeps/s.json")["config_is_search_best"]
    with pytest.raises(ValueError, match="searched sac-tracking.yml; the agent td3-tracking seed 0 trained td3-tracking.yml"):
        tuning_entry(_summary(better, committed, yaml="sac-tracking"), meta, "sweeps/s.json")


def test_a_label_declared_a_variant_of_the_searched_yaml_records_that_search():
    committed = yaml_point("td3", "td3-tracking")
    meta = {
        "algo": "td3",
        "label": "td3-integral",
        "seed": 1,
        "hyperparameters_file": "td3-integral.yml",
        "hyperparameters": load_hyperparams("td3-tracking"),
    }
    with pytest.raises(ValueError, match="searched td3-tracking.yml; the agent td3-integral seed 1 trained td3-integral.yml$"):
        tuning_entry(_summary(committed, {**committed, "tau": 0.02}), meta, "sweeps/s.json")
    entry = tuning_entry(_summary(committed, {**committed, "tau": 0.02}), meta, "sweeps/s.json", "td3-tracking")
    assert entry["searched_yaml"] == "td3-tracking.yml" and entry["config_is_search_best"]
    with pytest.raises(ValueError, match=r"declared a variant of sac-tracking.yml"):
        tuning_entry(_summary(committed, committed), meta, "sweeps/s.json", "sac-tracking")


def test_record_tuning_changes_only_the_tuning_entry_of_each_agents_metadata(tmp_path):
    seed = tmp_path / "td3-tracking" / "randomised" / "seed0"
    seed.mkdir(parents=True)
    meta = {
        "algo": "td3",
        "label": "td3-tracking",
        "seed": 0,
        "hyperparameters_file": "td3-tracking.yml",
        "hyperparameters": load_hyperparams("td3-tracking"),
        "timesteps": 5,
    }
    (seed / "metadata.json").write_text(json.dumps(meta))
    (seed / "model.zip").write_bytes(b"zip")
    summary = tmp_path / "s.json"
    point = yaml_point("td3", "td3-tracking")
    summary.write_text(json.dumps(_summary(point, {**point, "tau": 0.02})))
    assert main(["record-tuning", str(summary), str(tmp_path / "td3-tracking")]) == 0
    written = json.loads((seed / "metadata.json").read_text())
    assert {k: v for k, v in written.items() if k != "tuning"} == meta
    assert written["tuning"]["config_is_search_best"] and written["tuning"]["sweep"] == "s"
    assert (seed / "model.zip").read_bytes() == b"zip"


def test_record_tuning_refuses_up_front_and_writes_no_agent_if_any_is_refused(tmp_path, capsys):
    """A usage error (exit 2), and the agents of the labels before the refused one are left as they were."""
    seed = tmp_path / "td3-tracking" / "randomised" / "seed0"
    seed.mkdir(parents=True)
    meta = {
        "algo": "td3",
        "label": "td3-tracking",
        "seed": 0,
        "hyperparameters_file": "td3-tracking.yml",
        "hyperparameters": load_hyperparams("td3-tracking"),
        "timesteps": 5,
    }
    (seed / "metadata.json").write_text(json.dumps(meta))
    other = tmp_path / "sac-tracking" / "randomised" / "seed0"
    other.mkdir(parents=True)
    (other / "metadata.json").write_text(json.dumps({**meta, "algo": "sac", "label": "sac-tracking"}))
    summary = tmp_path / "s.json"
    point = yaml_point("td3", "td3-tracking")
    summary.write_text(json.dumps(_summary(point, {**point, "tau": 0.02})))
    before = (seed / "metadata.json").read_text()
    for labels, named in (
        ([tmp_path / "td3-tracking", tmp_path / "nothing"], "no saved agent below"),
        ([tmp_path / "td3-tracking", tmp_path / "sac-tracking"], "is not a search of sac"),
    ):
        with pytest.raises(SystemExit) as info:
            main(["record-tuning", str(summary), *map(str, labels)])
        err = capsys.readouterr().err
        assert info.value.code == 2 and named in err and "Traceback" not in err, err
        assert (seed / "metadata.json").read_text() == before
