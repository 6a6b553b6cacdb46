"""The critics' batch renormalisation: the fused warm-up layer against TorchRL's."""

from __future__ import annotations

import torch
from torchrl.modules import BatchRenorm1d

from occluded_grasp_agents.models import WarmupFusedBatchRenorm1d


def _pair(warmup_steps: int) -> tuple[BatchRenorm1d, WarmupFusedBatchRenorm1d]:
    torch.manual_seed(0)
    reference = BatchRenorm1d(32, warmup_steps=warmup_steps)
    with torch.no_grad():
        reference.weight.uniform_(0.5, 1.5)
        reference.bias.uniform_(-0.5, 0.5)
    fused = WarmupFusedBatchRenorm1d(32, warmup_steps=warmup_steps)
    fused.load_state_dict(reference.state_dict())
    return reference, fused


def _step(layer: torch.nn.Module, x: torch.Tensor, w: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    x = x.clone().requires_grad_()
    y = layer(x)
    (y * w).pow(2).sum().backward()
    assert x.grad is not None
    return y.detach(), x.grad


def test_the_fused_warm_up_matches_torchrl_in_outputs_statistics_and_gradients() -> None:
    reference, fused = _pair(warmup_steps=3)
    generator = torch.Generator().manual_seed(1)
    for batch in range(5):  # three warm-up batches, then renormalisation (TorchRL's own forward)
        x = 3.0 * torch.randn(64, 32, generator=generator) + 1.0
        w = torch.randn(64, 32, generator=generator)
        (y_ref, g_ref), (y, g) = _step(reference, x, w), _step(fused, x, w)
        torch.testing.assert_close(y, y_ref, rtol=1e-5, atol=1e-5)
        torch.testing.assert_close(g, g_ref, rtol=1e-4, atol=1e-4)
        torch.testing.assert_close(fused.running_mean, reference.running_mean, rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(fused.running_var, reference.running_var, rtol=1e-5, atol=1e-6)
        assert int(fused.num_batches_tracked) == int(reference.num_batches_tracked) == batch + 1
    fused.load_state_dict(reference.state_dict())
    reference.eval()
    fused.eval()
    x = torch.randn(8, 32, generator=generator)
    assert torch.equal(fused(x), reference(x))  # evaluation: TorchRL's own code


def test_the_warm_up_normalises_each_feature_of_the_batch() -> None:
    layer = WarmupFusedBatchRenorm1d(4, warmup_steps=10)
    x = torch.tensor([[1.0, 2.0, 3.0, 4.0], [3.0, 6.0, 9.0, 12.0]])
    torch.testing.assert_close(layer(x), torch.tensor([[-1.0] * 4, [1.0] * 4]), rtol=0, atol=1e-4)
    # running statistics move by the momentum (0.01) towards the batch's mean and unbiased variance
    torch.testing.assert_close(layer.running_mean, 0.01 * torch.tensor([2.0, 4.0, 6.0, 8.0]))
    torch.testing.assert_close(layer.running_var, 0.99 + 0.01 * torch.tensor([2.0, 8.0, 18.0, 32.0]))
