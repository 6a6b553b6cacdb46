"""Actor and critic networks (TorchRL modules) and the network spec stored in checkpoints."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule, TensorDictSequential
from torch import nn
from torch._C._functorch import is_batchedtensor
from torchrl.data import Bounded
from torchrl.modules import MLP, BatchRenorm1d, ProbabilisticActor, TanhNormal, ValueOperator

#: The policy and the critics read these keys; the goal is a separate input so that hindsight
#: relabelling (which rewrites ``desired_goal``) is seen by the networks.
OBSERVATION_KEYS = ("observation", "desired_goal")
#: Training batches for which the critics' batch renormalisation is plain batch normalisation.
BATCH_RENORM_WARMUP = 100_000


class WarmupFusedBatchRenorm1d(BatchRenorm1d):
    """TorchRL's ``BatchRenorm1d`` whose warm-up phase runs as one native batch-norm call.

    Why by hand: during warm-up (``warmup_steps`` training batches, all of a 60k-step CrossQ run
    here) the layer is plain batch normalisation with running statistics, which TorchRL computes
    from a dozen elementwise tensor ops plus a two-pass variance: 11 of a looped CrossQ update's
    29 ms on CPU (``benchmarks/bench_crossq_update.py``). ``nn.functional.batch_norm`` gives the
    same outputs, running statistics and gradients up to float32 rounding. After warm-up, in
    evaluation, in smooth mode and under ``torch.vmap`` (the critics evaluated together, where
    the warm-up count cannot be read) it is TorchRL's own forward. Same parameters and buffers,
    so checkpoints load into either class.
    """

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if (
            not self.training
            or self.smooth
            or is_batchedtensor(x)
            or int(self.num_batches_tracked) >= self.warmup_steps
        ):
            return super().forward(x)  # type: ignore[no-any-return]
        self.num_batches_tracked += 1
        return nn.functional.batch_norm(
            x, self.running_mean, self.running_var, self.weight, self.bias, True, self.momentum, self.eps
        )


@dataclass(frozen=True)
class NetworkSpec:
    """What it takes to rebuild the networks of a checkpoint."""

    observation_dim: int
    goal_dim: int
    action_dim: int
    hidden_sizes: tuple[int, ...]
    #: LayerNorm after each hidden layer of the critics (as in RLPD, Ball et al. 2023)
    critic_layer_norm: bool = False
    #: Batch renormalisation after each hidden layer of the critics (CrossQ, Bhatt et al. 2024)
    critic_batch_renorm: bool = False

    def __post_init__(self) -> None:
        if self.critic_layer_norm and self.critic_batch_renorm:
            raise ValueError("a critic takes LayerNorm or batch renormalisation, not both")

    def to_json(self) -> dict[str, object]:
        values = {**asdict(self), "hidden_sizes": list(self.hidden_sizes)}
        for flag in ("critic_layer_norm", "critic_batch_renorm"):
            if not values[flag]:
                del values[flag]  # the manifests of plain critics stay as they were
        return values

    @classmethod
    def from_json(cls, values: dict[str, object]) -> NetworkSpec:
        return cls(
            observation_dim=int(values["observation_dim"]),  # type: ignore[call-overload]
            goal_dim=int(values["goal_dim"]),  # type: ignore[call-overload]
            action_dim=int(values["action_dim"]),  # type: ignore[call-overload]
            hidden_sizes=tuple(int(h) for h in values["hidden_sizes"]),  # type: ignore[attr-defined]
            critic_layer_norm=bool(values.get("critic_layer_norm", False)),
            critic_batch_renorm=bool(values.get("critic_batch_renorm", False)),
        )


def make_actor(spec: NetworkSpec) -> ProbabilisticActor:
    """Tanh-Gaussian policy: MLP → (loc, scale) → TanhNormal on [−1, 1]."""
    mlp = MLP(
        in_features=spec.observation_dim + spec.goal_dim,
        out_features=2 * spec.action_dim,
        num_cells=list(spec.hidden_sizes),
        activation_class=nn.ReLU,
    )
    module = TensorDictSequential(
        TensorDictModule(mlp, in_keys=list(OBSERVATION_KEYS), out_keys=["actor_params"]),
        TensorDictModule(
            NormalParamExtractor(scale_mapping="biased_softplus_1.0", scale_lb=1e-4),  # type: ignore[arg-type]
            in_keys=["actor_params"],
            out_keys=["loc", "scale"],
        ),
    )
    action_spec = Bounded(-torch.ones(spec.action_dim), torch.ones(spec.action_dim), (spec.action_dim,))
    return ProbabilisticActor(
        module,
        in_keys=["loc", "scale"],
        spec=action_spec,
        distribution_class=TanhNormal,
        distribution_kwargs={"low": -1.0, "high": 1.0},
        return_log_prob=False,
    )


def make_critic(spec: NetworkSpec) -> ValueOperator:
    """Q(o, g, a): one MLP; SACLoss makes the twin (and the targets) from its parameters.

    With ``critic_layer_norm`` each hidden layer is Linear → LayerNorm → ReLU: normalised
    features bound how far the critics can extrapolate, which keeps many updates per env step
    stable (RLPD). With ``critic_batch_renorm`` it is Linear → BatchRenorm1d → ReLU (TorchRL's
    layer with a fused warm-up, ``WarmupFusedBatchRenorm1d``; its default momentum), as CrossQ
    needs: the loss pushes the transitions and their successors through the critic as one
    batch, so both see the same statistics. The layers
    act as plain batch normalisation for their first ``BATCH_RENORM_WARMUP`` training batches,
    the CrossQ authors' 100k (TorchRL's default is 10k; with it the Ground critics diverged soon
    after the switch, see the experiment journal).
    """
    norm: dict[str, object] = {}
    if spec.critic_layer_norm:
        norm = {
            "norm_class": nn.LayerNorm,
            "norm_kwargs": [{"normalized_shape": h} for h in spec.hidden_sizes],
        }
    if spec.critic_batch_renorm:
        norm = {
            "norm_class": WarmupFusedBatchRenorm1d,
            "norm_kwargs": [
                {"num_features": h, "warmup_steps": BATCH_RENORM_WARMUP} for h in spec.hidden_sizes
            ],
        }
    net = MLP(
        in_features=spec.observation_dim + spec.goal_dim + spec.action_dim,
        out_features=1,
        num_cells=list(spec.hidden_sizes),
        activation_class=nn.ReLU,
        **norm,
    )
    return ValueOperator(net, in_keys=[*OBSERVATION_KEYS, "action"])
