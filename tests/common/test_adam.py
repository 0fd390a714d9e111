"""LeanAdam: torch.optim.Adam's updates to the bit, a learning rate per parameter."""
import pytest
import torch

from phyplan_agents.common.adam import LeanAdam

torch.set_num_threads(1)
SHAPES = ((4, 3), (4,), ())


def _trained(use_torch: bool, dtype: torch.dtype, foreach: bool) -> list[torch.Tensor]:
    torch.manual_seed(0)
    weight, bias, idle = (torch.nn.Parameter(torch.randn(shape, dtype=dtype)) for shape in SHAPES)
    rates = [(weight, 1e-2), (bias, 0.1), (idle, 0.3)]  # idle never gets a gradient (log Z under flow matching)
    optimiser = torch.optim.Adam([{"params": [p], "lr": lr} for p, lr in rates], foreach=foreach) if use_torch \
        else LeanAdam(rates)
    for step in range(30):
        inputs = torch.randn(8, 3, dtype=dtype)
        loss = (inputs @ weight.T + bias).tanh().square().mean() * (1 + step % 3)
        loss.backward()
        optimiser.step()
        if use_torch:
            optimiser.zero_grad()
    return [p.detach().clone() for p, _ in rates]


@pytest.mark.parametrize("dtype, foreach", [(torch.float32, True), (torch.float64, False)])
def test_it_gives_torch_adams_parameters_to_the_bit(dtype, foreach):
    ours = _trained(False, dtype, foreach)
    assert all(torch.equal(a, b) for a, b in zip(ours, _trained(True, dtype, foreach)))
    torch.manual_seed(0)
    initial = [torch.randn(shape, dtype=dtype) for shape in SHAPES]
    assert not torch.equal(ours[0], initial[0]) and torch.equal(ours[2], initial[2])  # trained; idle untouched


def test_it_clears_the_gradients_it_applied_and_refuses_a_bad_rate():
    parameter = torch.nn.Parameter(torch.ones(2))
    (parameter * 3.0).sum().backward()
    LeanAdam([(parameter, 0.1)]).step()
    assert parameter.grad is None and torch.allclose(parameter.detach(), torch.full((2,), 0.9))
    with pytest.raises(ValueError, match="-1"):
        LeanAdam([(parameter, -1.0)])
