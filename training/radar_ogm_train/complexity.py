"""Parameter and GMAC counter.

MACs are counted with forward hooks on the layers that multiply: Conv1d/2d/3d
(out elements × C_in/groups × kernel volume), Linear (out elements × in features). BatchNorm,
activations, pooling, interpolation, softmax and the rendering are not counted (as in the
usual thop/fvcore conventions; they are < 1 % here). Batch 1.
"""

from __future__ import annotations

import math

import torch
import torch.nn as nn


def count_macs(model: nn.Module, *inputs: torch.Tensor) -> int:
    total = 0

    def conv_hook(m, inp, out):
        nonlocal total
        k = math.prod(m.kernel_size)
        total += out.numel() * (m.in_channels // m.groups) * k

    def linear_hook(m, inp, out):
        nonlocal total
        total += out.numel() * m.in_features

    hooks = []
    for m in model.modules():
        if isinstance(m, (nn.Conv1d, nn.Conv2d, nn.Conv3d)):
            hooks.append(m.register_forward_hook(conv_hook))
        elif isinstance(m, nn.Linear):
            hooks.append(m.register_forward_hook(linear_hook))
    was_training = model.training
    model.eval()
    try:
        with torch.no_grad():
            model(*inputs)
    finally:
        for h in hooks:
            h.remove()
        model.train(was_training)
    batch = inputs[0].shape[0]
    return total // batch


def count_params(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


def summary(model: nn.Module, *inputs: torch.Tensor) -> dict:
    return {"params": count_params(model), "gmacs": count_macs(model, *inputs) / 1e9}
