"""DiffusionNet (Sharp, Attaiki, Crane, Ovsjanikov, ACM TOG 2022), written for this project.

Plain-tensor interface, ONNX-friendly: every operator is a dense tensor or a COO index/value
tensor; the sparse gradient is a gather followed by a scatter-add. For one mesh of n vertices:

* ``x`` (n, C) features; ``mass`` (n,); ``evals`` (k,); ``evecs`` (n, k) mass-orthonormal;
* ``grad_rows``, ``grad_cols`` (nnz,) int64 and ``grad_x``, ``grad_y`` (nnz,) float: the tangent
  gradient operator (see :mod:`mmpartial.models.geometry`).

The gradient of a block's diffused features is taken in the eigenbasis (session 16): the diffused
features are ``xd = Phi @ spec`` (``spec`` (k, C) the decayed spectral coefficients), so
``G xd = (G Phi) @ spec`` exactly, and :func:`gradient_basis` makes ``[Phi; G_x Phi; G_y Phi]``
(3n, k) once per forward; every block then does one dense product instead of a diffusion product
and two gathers and scatter-adds of C columns. It is the same function (the two orders agree to
1e-11 in float64); in float32 it rounds differently, and closer to float64: on 4 SHREC'16 pairs the
logits' largest error against the float64 network is 0.8-2.3e-3 against 1.3-8.8e-3 for the gradient
of the rounded ``xd`` (``bench/onnx_reassociation.py`` records both). Checkpoints are unchanged.
"""
from __future__ import annotations

import math

import torch
from torch import nn


def sparse_apply(rows, cols, vals, x, n: int):
    """``(G x)`` for a COO matrix G (n, n): ``x`` (n, C) -> (n, C), by gather and scatter-add."""
    src = vals[:, None] * x.index_select(0, cols)
    index = rows[:, None].expand(-1, x.shape[1])
    return torch.zeros(n, x.shape[1], dtype=x.dtype, device=x.device).scatter_add(0, index, src)


DECAY_FLOOR = 1e-30  # heat-kernel factors below this are set to exactly 0 (see SpectralDiffusion)


class SpectralDiffusion(nn.Module):
    """Heat diffusion with a learned time per channel, in the truncated eigenbasis.

    ``x -> Phi diag(exp(-lambda t_c)) Phi^T M x`` per channel c; ``t_c >= 0`` (clamped).

    Factors ``exp(-lambda_i t_c)`` below :data:`DECAY_FLOOR` are replaced by exact zeros. For long
    times and high frequencies they underflow towards float32's subnormal range (below 1.2e-38),
    and a matrix product with subnormal entries is many times slower on x86 CPUs: on the shipped
    model at the working resolution the products ``Phi @ spec`` took most of the network's time
    (docs/learning.md, "Subnormal numbers"). A term below 1e-30 of its spectral coefficient changes
    no float32 output, so the result is the same to the last bit in the cases measured.
    """

    def __init__(self, channels: int, t_min: float = 1e-3, t_max: float = 1e-1):
        super().__init__()
        t0 = torch.logspace(math.log10(t_min), math.log10(t_max), channels)
        self.time = nn.Parameter(t0)

    def coefficients(self, x, mass, evals, evecs):
        """(k, C) the diffused features' coefficients in the eigenbasis: ``forward = evecs @ coefficients``."""
        t = torch.clamp(self.time, min=1e-8)
        spec = evecs.transpose(0, 1) @ (mass[:, None] * x)  # (k, C)
        decay = torch.exp(-evals[:, None] * t[None, :])
        return torch.where(decay > DECAY_FLOOR, spec * decay, torch.zeros_like(spec))

    def forward(self, x, mass, evals, evecs):
        return evecs @ self.coefficients(x, mass, evals, evecs)


def gradient_basis(evecs, grad_rows, grad_cols, grad_x, grad_y):
    """(3, n, k): the eigenbasis ``evecs`` (n, k) and its tangent gradients ``G_x Phi``, ``G_y Phi``
    (the COO gradient operator of the module docstring), stacked for :meth:`DiffusionBlock.forward`."""
    n = evecs.shape[0]
    gx = sparse_apply(grad_rows, grad_cols, grad_x, evecs, n)
    gy = sparse_apply(grad_rows, grad_cols, grad_y, evecs, n)
    return torch.stack([evecs, gx, gy])


class GradientFeatures(nn.Module):
    """``tanh(Re(conj(g) * (A g)))`` per channel, with g the complex tangent gradient and A complex-linear."""

    def __init__(self, channels: int):
        super().__init__()
        self.A_re = nn.Linear(channels, channels, bias=False)
        self.A_im = nn.Linear(channels, channels, bias=False)

    def forward(self, gx, gy):
        b_re = self.A_re(gx) - self.A_im(gy)
        b_im = self.A_re(gy) + self.A_im(gx)
        return torch.tanh(gx * b_re + gy * b_im)


class DiffusionBlock(nn.Module):
    """Diffusion, spatial gradient features, per-vertex MLP; residual."""

    def __init__(self, channels: int, hidden: int, dropout: float = 0.0, t_min=1e-3, t_max=1e-1):
        super().__init__()
        self.diffusion = SpectralDiffusion(channels, t_min, t_max)
        self.gradient = GradientFeatures(channels)
        layers = [nn.Linear(3 * channels, hidden), nn.ReLU()]
        if dropout > 0:
            layers.append(nn.Dropout(dropout))
        layers.append(nn.Linear(hidden, channels))
        self.mlp = nn.Sequential(*layers)

    def forward(self, x, mass, evals, evecs, basis):
        """``x`` (n, C) -> (n, C); ``basis`` (3, n, k): :func:`gradient_basis` of the mesh."""
        y = basis @ self.diffusion.coefficients(x, mass, evals, evecs)  # (3, n, C): xd, G_x xd, G_y xd
        return x + self.mlp(torch.cat([x, y[0], self.gradient(y[1], y[2])], dim=1))


class DiffusionNet(nn.Module):
    """Linear in, ``n_blocks`` :class:`DiffusionBlock`, linear out. Shapes: (n, c_in) -> (n, c_out)."""

    def __init__(self, c_in: int, c_out: int, width: int = 64, n_blocks: int = 4, dropout: float = 0.0,
                 t_min: float = 1e-3, t_max: float = 1e-1):
        super().__init__()
        self.lin_in = nn.Linear(c_in, width)
        self.blocks = nn.ModuleList(
            DiffusionBlock(width, width, dropout, t_min, t_max) for _ in range(n_blocks)
        )
        self.lin_out = nn.Linear(width, c_out)

    def forward(self, x, mass, evals, evecs, grad_rows, grad_cols, grad_x, grad_y):
        basis = gradient_basis(evecs, grad_rows, grad_cols, grad_x, grad_y)
        x = self.lin_in(x)
        for block in self.blocks:
            x = block(x, mass, evals, evecs, basis)
        return self.lin_out(x)
