"""Ray, for the optional cluster mode: addresses, connections, and TorchRL's ``RayCollector``.

Installed with ``pip install "occluded-grasp-agents[ray]"``; nothing else in the package needs it.
``--ray-address`` takes ``local`` (start a Ray instance on this machine for the command),
``auto`` (join the cluster ``ray start`` made on this machine) or ``HOST:PORT`` (a head node;
``ray://HOST:PORT`` for a Ray client connection).
"""

from __future__ import annotations

import contextlib
import re
import sys
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, Final

from torchrl.collectors import Collector
from torchrl.envs.utils import ExplorationType

INSTALL_HINT: Final = "pip install 'occluded-grasp-agents[ray]'"
_ADDRESS: Final = re.compile(r"local|auto|(ray://)?[A-Za-z0-9_.\-]+:\d{1,5}")


def check_ray_address(address: str) -> None:
    """Raise a ``ValueError`` naming ``address`` unless it is ``local``, ``auto`` or HOST:PORT."""
    if _ADDRESS.fullmatch(address) is None:
        raise ValueError(
            f"ray_address={address!r}; allowed: local, auto, HOST:PORT or ray://HOST:PORT (empty: no Ray)"
        )


def import_ray() -> Any:
    try:
        import ray
    except ImportError as err:
        raise ImportError(f"--ray-address needs Ray ({err}); {INSTALL_HINT}") from None
    return ray


def local_init_kwargs() -> dict[str, Any]:
    """``ray.init`` arguments for a Ray started here: no dashboard, workers' output in Ray's logs.

    Ray refuses a temp dir inside the virtualenv it runs from (nox sets ``TMPDIR`` there): its
    workers then die at start while the caller waits for them forever. There, its files go to
    ``/tmp/ray`` instead.
    """
    kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
    temp, venv = Path(tempfile.gettempdir()).resolve(), Path(sys.prefix).resolve()
    if temp == venv or venv in temp.parents:
        kwargs["_temp_dir"] = "/tmp/ray"
    return kwargs


def init_config(address: str) -> dict[str, Any]:
    """``ray.init`` arguments for ``address`` (``local`` starts Ray here, without its dashboard).

    The workers' output stays in Ray's log files (``/tmp/ray/session_latest/logs``): the remote
    collectors print their whole configuration on start. Their errors reach the caller anyway,
    with the remote traceback, as Ray's exceptions.
    """
    check_ray_address(address)
    if address == "local":
        return {"address": None, **local_init_kwargs()}
    return {"address": address, "log_to_driver": False}


@contextlib.contextmanager
def ray_connection(address: str) -> Iterator[Any]:
    """Ray, connected for the block; a connection that was open before is used and left open."""
    ray = import_ray()
    if ray.is_initialized():
        yield ray
        return
    ray.init(**init_config(address))
    try:
        yield ray
    finally:
        ray.shutdown()


def make_ray_collector(
    env_factories: Sequence[Any],
    policy: Any,
    *,
    address: str,
    frames_per_batch: int,
    random_frames: int,
    sync: bool,
) -> Any:
    """TorchRL's ``RayCollector``: one remote ``Collector`` per env factory, one CPU and no GPU
    each (collection runs MuJoCo on CPU), the policy's weights pushed before every batch."""
    import_ray()
    from torchrl.collectors.distributed import RayCollector

    count = len(env_factories)
    collector = RayCollector(
        list(env_factories),
        policy,
        frames_per_batch=frames_per_batch,
        # RayCollector (TorchRL 0.15) stops at once on -1, the other collectors' "forever".
        total_frames=sys.maxsize,
        init_random_frames=random_frames,
        reset_at_each_iter=True,
        exploration_type=ExplorationType.RANDOM,
        collector_class=Collector,
        collector_kwargs=[{"auto_register_policy_transforms": False} for _ in range(count)],
        num_collectors=count,
        sync=sync,
        update_after_each_batch=True,
        ray_init_config=init_config(address),
        remote_configs={"num_cpus": 1, "num_gpus": 0},
    )
    collector.update_policy_weights_()  # the first batch too runs the caller's weights
    return collector
