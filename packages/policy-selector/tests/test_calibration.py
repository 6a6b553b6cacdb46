"""Calibrated critics: written, checked against their actors, loaded; the shipped ones choose right."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import gymnasium
import pytest

from occluded_grasp_agents import load_policy
from occluded_grasp_agents.evaluate import EVAL_SEED_BASE
from occluded_grasp_agents.fqe import FQEConfig
from occluded_grasp_env import version_of
from policy_selector import from_checkpoints, from_pretrained
from policy_selector.calibration import (
    CALIBRATION_FILE,
    CRITIC_FILE,
    apply_calibration,
    calibrate,
    common_discount,
    save_calibration,
    shipped_calibration,
)
from policy_selector.cli import main
from policy_selector.scenarios import expected_policy, scenario_env_id

TINY = FQEConfig(updates=3, batch_size=8)
#: The pretrained pair was trained at two discounts (Ground 0.99, Side 0.95): a fit needs one.
TINY_AT_ONE_GAMMA = FQEConfig(updates=3, batch_size=8, gamma=0.95)


@pytest.fixture(scope="module")
def calibration(tmp_path_factory: pytest.TempPathFactory) -> Path:
    policies = {"ground": load_policy("ground"), "side": load_policy("side")}
    records = calibrate(policies, scenarios=("side",), episodes=1, config=TINY_AT_ONE_GAMMA)
    folder = tmp_path_factory.mktemp("calibration")
    save_calibration(folder, records)
    return folder


#: The env version the pretrained policies were trained on.
PRETRAINED_VERSION = version_of(load_policy("ground").env_id)


def _first_observation(scenario: str, seed: int) -> dict:  # type: ignore[type-arg]
    env = gymnasium.make(scenario_env_id(scenario, PRETRAINED_VERSION))
    obs, _ = env.reset(seed=seed)
    env.close()
    return obs  # type: ignore[no-any-return]


def test_calibration_records_what_it_fitted_and_for_which_actor(calibration: Path) -> None:
    for name in ("ground", "side"):
        meta = json.loads((calibration / name / CALIBRATION_FILE).read_text())
        assert meta["actor_sha256"] == load_policy(name).manifest["files"]["actor.safetensors"]
        assert meta["scenarios"] == ["side"] and meta["episodes_per_scenario"] == 1
        assert meta["fqe"]["updates"] == 3 and meta["fqe"]["gamma"] == 0.95
        (values,) = meta["first_step_values"]
        assert values["scenario"] == "side" and values["return_40_steps"] < 0
        assert "critic_state" not in meta and (calibration / name / CRITIC_FILE).is_file()


def test_applied_calibration_changes_the_critics_and_not_the_actions(calibration: Path) -> None:
    obs = _first_observation("side", 5)
    trained = {"ground": load_policy("ground"), "side": load_policy("side")}
    calibrated = {"ground": load_policy("ground"), "side": load_policy("side")}
    apply_calibration(calibrated, calibration)
    for name in trained:
        action = trained[name].act(obs)
        assert (calibrated[name].act(obs) == action).all()
        assert calibrated[name].q_value(obs, action) != trained[name].q_value(obs, action)


def test_a_calibration_for_another_actor_is_refused(calibration: Path, tmp_path: Path) -> None:
    swapped = tmp_path / "swapped"
    shutil.copytree(calibration / "side", swapped / "ground")
    with pytest.raises(ValueError, match=r"calibrated for the actor .* but policy 'ground' has actor"):
        apply_calibration({"ground": load_policy("ground")}, swapped)


def test_a_replaced_critic_file_is_refused(calibration: Path, tmp_path: Path) -> None:
    tampered = tmp_path / "tampered"
    shutil.copytree(calibration, tampered)
    shutil.copy(calibration / "ground" / CRITIC_FILE, tampered / "side" / CRITIC_FILE)
    with pytest.raises(ValueError, match="SHA-256 differs"):
        apply_calibration({"side": load_policy("side")}, tampered)


def test_a_missing_calibration_names_what_is_there(calibration: Path) -> None:
    message = r"no calibration for policy 'top' \(found: \['ground', 'side'\]\)"
    with pytest.raises(FileNotFoundError, match=message):
        apply_calibration({"top": load_policy("side")}, calibration)


def test_policies_trained_at_other_discounts_are_fitted_at_one_given() -> None:
    ground, side = load_policy("ground"), load_policy("side")
    assert (ground.manifest["train_config"]["gamma"], side.manifest["train_config"]["gamma"]) == (0.99, 0.95)
    policies = {"ground": ground, "side": side}
    message = r"trained at different discounts \{'ground': 0.99, 'side': 0.95\}.*calibrate --gamma G"
    with pytest.raises(ValueError, match=message):
        calibrate(policies, scenarios=("side",), episodes=1, config=TINY)
    assert common_discount(policies, FQEConfig(gamma=0.97)).gamma == 0.97
    assert common_discount({"ground": ground}, TINY).gamma == 0.99  # the one training γ


def test_a_calibration_fitted_at_two_discounts_is_refused(calibration: Path, tmp_path: Path) -> None:
    mixed = tmp_path / "mixed"
    shutil.copytree(calibration, mixed)
    meta_path = mixed / "side" / CALIBRATION_FILE
    meta = json.loads(meta_path.read_text())
    meta["fqe"]["gamma"] = 0.99
    meta_path.write_text(json.dumps(meta))
    policies = {"ground": load_policy("ground"), "side": load_policy("side")}
    with pytest.raises(ValueError, match=r"different discounts \{'ground': 0.95, 'side': 0.99\}"):
        apply_calibration(policies, mixed)


def test_the_qvalue_rule_refuses_trained_critics_of_different_discounts() -> None:
    sources = {"ground": "ground", "side": "side"}  # trained at 0.99 and 0.95
    with pytest.raises(ValueError, match=r"selector='qvalue' over trained critics of different discounts"):
        from_checkpoints("qvalue", sources)
    assert from_checkpoints("size", sources).policies.keys() == {"ground", "side"}
    calibrated = from_checkpoints("qvalue", sources, calibration=shipped_calibration())
    assert calibrated.policies.keys() == {"ground", "side"}


def test_calibrate_command_refuses_a_discount_out_of_range(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit):
        main(["calibrate", "--out", str(tmp_path), "--gamma", "1.5"])
    assert r"gamma=1.5 must be in [0, 1)" in capsys.readouterr().err


def test_unknown_calibration_scenarios_are_refused() -> None:
    with pytest.raises(ValueError, match=r"scenarios \['diagonal'\] unknown"):
        calibrate({"side": load_policy("side")}, scenarios=("diagonal",), episodes=1, config=TINY)


def test_the_shipped_calibration_belongs_to_the_pretrained_policies() -> None:
    folder = shipped_calibration()
    apply_calibration({"ground": load_policy("ground"), "side": load_policy("side")}, folder)
    for name in ("ground", "side"):
        meta = json.loads((folder / name / CALIBRATION_FILE).read_text())
        assert meta["scenarios"] == ["ground", "side", "none"]
        assert meta["episodes_per_scenario"] >= 100


@pytest.mark.parametrize("scenario", ["ground", "side", "none"])
def test_highest_calibrated_q_picks_the_right_policy(scenario: str) -> None:
    """At the first step of evaluation episodes (seeds the calibration never saw)."""
    policy = from_pretrained("qvalue")
    for seed in range(EVAL_SEED_BASE, EVAL_SEED_BASE + 3):
        env = gymnasium.make(scenario_env_id(scenario, PRETRAINED_VERSION))
        obs, info = env.reset(seed=seed)
        env.close()
        policy.reset(info)
        policy.act(obs)
        assert policy.chosen == expected_policy(scenario), policy.reason


def test_uncalibrated_pretrained_critics_are_refused_and_would_rank_wrongly() -> None:
    """The trained critics are at two discounts, so the rule refuses them; they would also rate
    the other task's states too well (the documented failure: Side's above Ground's on Ground)."""
    with pytest.raises(ValueError, match="over trained critics of different discounts"):
        from_pretrained("qvalue", calibrated=False)
    obs = _first_observation("ground", EVAL_SEED_BASE)
    trained = {name: load_policy(name) for name in ("ground", "side")}
    values = {name: policy.q_value(obs, policy.act(obs)) for name, policy in trained.items()}
    assert values["side"] > values["ground"], values


def test_evaluate_refuses_a_calibration_that_is_not_a_folder(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["evaluate", "--episodes", "1", "--calibration", "/no/such/folder"])
    assert "--calibration /no/such/folder: not a folder (nor 'auto' or 'none')" in capsys.readouterr().err


def test_calibrate_command_writes_a_loadable_calibration(tmp_path: Path) -> None:
    out = tmp_path / "cal"
    argv = ["calibrate", "--out", str(out), "--scenario", "none", "--episodes", "1", "--updates", "2"]
    argv += ["--gamma", "0.95"]  # the pretrained pair's discounts differ
    assert main(argv) == 0
    meta = json.loads((out / "side" / CALIBRATION_FILE).read_text())
    assert meta["sources"] == {"ground": "ground", "side": "side"} and meta["scenarios"] == ["none"]
    apply_calibration({"ground": load_policy("ground"), "side": load_policy("side")}, out)


def test_calibrate_command_refuses_zero_episodes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["calibrate", "--out", str(tmp_path), "--episodes", "0"])
    assert "--episodes 0: must be >= 1" in capsys.readouterr().err
