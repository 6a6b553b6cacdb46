"""Loggers: CSV and TensorBoard by default; W&B (offline) and MLflow (file store) on request."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from agent_helpers import train

from occluded_grasp_agents.config import parse_loggers
from occluded_grasp_agents.loggers import WANDB_ID_FILE, check_installed


def test_logger_names_are_checked() -> None:
    assert parse_loggers("csv, tensorboard") == ["csv", "tensorboard"]
    for bad in ("", "csv,csv", "csv,neptune"):
        with pytest.raises(ValueError, match=r"a comma-separated subset of \['csv', 'tensorboard', 'wandb'"):
            parse_loggers(bad)


def test_a_missing_logger_package_names_its_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: None if name == "mlflow" else real(name))
    with pytest.raises(
        ImportError,
        match=r'--logger mlflow needs the mlflow package: pip install "occluded-grasp-agents\[mlflow\]"',
    ):
        check_installed(["csv", "mlflow"])


def test_wandb_offline_and_mlflow_file_store_log_the_run_and_its_resume(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("wandb")
    mlflow = pytest.importorskip("mlflow")
    monkeypatch.setenv("WANDB_MODE", "offline")
    monkeypatch.setenv("WANDB_SILENT", "true")
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    run = tmp_path / "run"
    train(run, total_steps=120, eval_interval=120, logger="csv,wandb,mlflow")
    wandb_id = (run / "logs" / WANDB_ID_FILE).read_text().strip()
    train(run, resume=True, total_steps=240, eval_interval=120, logger="csv,wandb,mlflow")
    assert (run / "logs" / WANDB_ID_FILE).read_text().strip() == wandb_id  # the same W&B run
    offline_runs = list((run / "logs" / "wandb").glob(f"offline-run-*-{wandb_id}"))
    assert len(offline_runs) == 2  # one per start, both of the same run id
    assert not (run / "logs" / "tensorboard").exists()  # only what was asked for

    mlflow.set_tracking_uri((run / "logs" / "mlruns").resolve().as_uri())
    experiment = mlflow.get_experiment_by_name("run")
    assert experiment is not None
    runs = mlflow.search_runs([experiment.experiment_id], output_format="list")
    assert len(runs) == 2
    steps = sorted(
        m.step
        for r in runs
        for m in mlflow.MlflowClient().get_metric_history(r.info.run_id, "eval/success_rate")
    )
    assert steps == [120, 240]
    assert all(json.loads(r.data.params["hidden_sizes"]) == [16, 16] for r in runs)
