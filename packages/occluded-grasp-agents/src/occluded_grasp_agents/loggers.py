"""The run's loggers, TorchRL's own classes: CSV and TensorBoard by default, W&B and MLflow too.

``--logger csv,tensorboard,wandb,mlflow`` (any subset, comma-separated). Each writes under the
run folder's ``logs/`` unless its service is configured otherwise:

* ``wandb``: a W&B run named after the run folder, online if you are logged in; ``WANDB_MODE=
  offline`` keeps it on disk (``logs/wandb/``). Its id is kept in ``logs/wandb_id.txt`` so a
  resumed run goes on logging to the same W&B run.
* ``mlflow``: an MLflow experiment named after the run folder, in MLflow's file store
  ``logs/mlruns`` unless ``MLFLOW_TRACKING_URI`` names another store. Each start or resume is
  one MLflow run of that experiment.

W&B and MLflow are optional: ``pip install "occluded-grasp-agents[wandb]"`` / ``[mlflow]``.
"""

from __future__ import annotations

import importlib.util
import os
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Final

from torchrl.record.loggers import CSVLogger, Logger, TensorboardLogger

from occluded_grasp_agents.io import write_text

#: The package each logger needs, and the extra that installs it.
_REQUIRES: Final = {
    "tensorboard": ("tensorboard", None),
    "wandb": ("wandb", "wandb"),
    "mlflow": ("mlflow", "mlflow"),
}
WANDB_ID_FILE: Final = "wandb_id.txt"


def check_installed(names: list[str]) -> None:
    """Raise ``ImportError`` naming the extra for a logger whose package is missing."""
    for name in names:
        module, extra = _REQUIRES.get(name, (None, None))
        if module is not None and importlib.util.find_spec(module) is None:
            how = f'pip install "occluded-grasp-agents[{extra}]"' if extra else f"pip install {module}"
            raise ImportError(f"--logger {name} needs the {module} package: {how}")


def open_loggers(names: list[str], log_dir: Path, run_name: str, config: Mapping[str, Any]) -> list[Logger]:
    """One TorchRL logger per name, writing under ``log_dir``; W&B and MLflow get the config too."""
    check_installed(names)
    loggers: list[Logger] = []
    for name in names:
        if name == "csv":
            loggers.append(CSVLogger(exp_name="csv", log_dir=str(log_dir)))
        elif name == "tensorboard":
            loggers.append(TensorboardLogger(exp_name="tensorboard", log_dir=str(log_dir)))
        elif name == "wandb":
            loggers.append(_wandb(log_dir, run_name, config))
        else:
            loggers.append(_mlflow(log_dir, run_name, config))
    return loggers


def _wandb(log_dir: Path, run_name: str, config: Mapping[str, Any]) -> Logger:
    from torchrl.record.loggers.wandb import WandbLogger

    id_file = log_dir / WANDB_ID_FILE
    if id_file.is_file():
        run_id = id_file.read_text().strip()
    else:
        run_id = uuid.uuid4().hex[:16]
        write_text(id_file, run_id + "\n")
    logger = WandbLogger(
        exp_name=run_name,
        save_dir=str(log_dir),
        id=run_id,
        project=os.environ.get("WANDB_PROJECT", "occluded-grasp"),
        log_env_packages=False,
    )
    logger.log_hparams(dict(config))
    return logger


def _mlflow(log_dir: Path, run_name: str, config: Mapping[str, Any]) -> Logger:
    import mlflow
    from torchrl.record.loggers.mlflow import MLFlowLogger

    uri = os.environ.get("MLFLOW_TRACKING_URI")
    if not uri:
        uri = (log_dir / "mlruns").resolve().as_uri()
        # MLflow 3 keeps its file store in maintenance mode and refuses it unless asked: a
        # folder beside the run needs no database server or SQLAlchemy.
        os.environ.setdefault("MLFLOW_ALLOW_FILE_STORE", "true")
    logger = MLFlowLogger(exp_name=run_name, tracking_uri=uri)
    # TorchRL's MLFlowLogger.log_hparams imports omegaconf, which this project does not need:
    # log the parameters directly (MLflow keeps them as strings).
    mlflow.log_params({key: str(value) for key, value in config.items()})
    return logger


def close_loggers(loggers: list[Logger]) -> None:
    """End the W&B and MLflow runs (CSV and TensorBoard write as they go)."""
    for logger in loggers:
        experiment = getattr(logger, "experiment", None)
        if type(logger).__name__ == "WandbLogger" and experiment is not None:
            experiment.finish()
        elif type(logger).__name__ == "MLFlowLogger":
            import mlflow

            mlflow.end_run()
