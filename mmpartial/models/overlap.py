"""DPFM-style overlap network (after Attaiki, Pai, Ovsjanikov, 3DV 2021), written for this project.

Pipeline for a (partial, full) pair, both in the pair's normalised units (full shape of unit area):

1. input features per vertex: HKS (intrinsic, computed inside the forward pass from the eigenbasis)
   and/or centred xyz;
2. a shared :class:`DiffusionNet` feature extractor on each shape;
3. on a farthest-point subsample of each shape: ``n_attention`` layers of self- then cross-attention
   between the two shapes' sample features;
4. back to every vertex by 3-nearest-sample inverse-distance interpolation (gather);
5. a shared DiffusionNet head on [features, attended features] gives one overlap logit per vertex,
   on both shapes.

:meth:`OverlapNet.forward` takes only plain tensors (:data:`SHAPE_INPUTS` per shape, partial first,
then full), so that the module exports to ONNX as is.
"""
from __future__ import annotations

import math

import torch
from torch import nn

from .diffusionnet import DiffusionNet

SHAPE_INPUTS = (
    "xyz", "mass", "evals", "evecs", "grad_rows", "grad_cols", "grad_x", "grad_y", "samples", "knn", "knn_w",
)
FEATURES = ("hks", "wks", "xyz", "hks+xyz")


def hks(evals, evecs, times):
    """(n, T) log heat kernel signature ``log(sum_k exp(-lambda_k t) phi_k^2)`` at ``times`` (T,)."""
    h = (evecs * evecs) @ torch.exp(-evals[:, None] * times[None, :])
    return torch.log(h + 1e-6)


def wks(evals, evecs, energies, sigma: float):
    """(n, E) log wave kernel signature (Aubry et al. 2011) at log-energies ``energies`` (E,):
    ``log(sum_k phi_k^2 g_k(e) / sum_k g_k(e))``, ``g_k(e) = exp(-(e - log lambda_k)^2 / (2 sigma^2))``;
    the zero eigenvalue(s) are left out (below 1e-6)."""
    valid = (evals > 1e-6).to(evecs.dtype)
    loge = torch.log(torch.clamp(evals, min=1e-6))
    g = torch.exp(-((energies[None, :] - loge[:, None]) ** 2) / (2 * sigma ** 2)) * valid[:, None]
    h = (evecs * evecs) @ g / (g.sum(dim=0, keepdim=True) + 1e-12)
    return torch.log(h + 1e-6)


def standardised(x, mass):
    """(n, C + 1): the channels of ``x`` (n, C) standardised by their area-weighted mean and deviation
    on this shape (vertex areas ``mass`` (n,); deviations floored at 0.01), and the shape's log area as
    one more channel."""
    area = mass.sum()
    w = (mass / area)[:, None]
    mean = (w * x).sum(dim=0, keepdim=True)
    # the floor (0.01 in log-signature units) keeps nearly constant channels near 0 instead of
    # amplifying their float32 rounding
    std = torch.sqrt((w * (x - mean) ** 2).sum(dim=0, keepdim=True) + 1e-4)
    return torch.cat([(x - mean) / std, torch.log(area).expand(x.shape[0], 1)], dim=1)


class Attention(nn.Module):
    """Multi-head scaled dot-product attention, queries (Sq, C) on keys/values (Sk, C); pre-norm residual.

    With ``match_score``, the best attention logit of each query per head (how well its best match in
    the other shape fits; softmax alone hides it) is projected and added too.
    """

    def __init__(self, channels: int, heads: int, match_score: bool = False):
        super().__init__()
        self.match = nn.Linear(heads, channels) if match_score else None
        if channels % heads:
            raise ValueError(f"width {channels} is not divisible by {heads} heads")
        self.heads = heads
        self.head_dim = channels // heads
        self.channels = channels
        self.norm_q = nn.LayerNorm(channels)
        self.norm_k = nn.LayerNorm(channels)
        self.q = nn.Linear(channels, channels)
        self.kv = nn.Linear(channels, 2 * channels)
        self.out = nn.Linear(channels, channels)

    def forward(self, xq, xk):
        h, d, C = self.heads, self.head_dim, self.channels
        q = self.q(self.norm_q(xq)).reshape(-1, h, d).transpose(0, 1)  # (h, Sq, d)
        k, v = self.kv(self.norm_k(xk)).chunk(2, dim=1)
        k = k.reshape(-1, h, d).transpose(0, 1)
        v = v.reshape(-1, h, d).transpose(0, 1)
        logits = q @ k.transpose(1, 2) / math.sqrt(d)  # (h, Sq, Sk)
        y = (torch.softmax(logits, dim=-1) @ v).transpose(0, 1).reshape(-1, C)
        out = xq + self.out(y)
        if self.match is not None:
            out = out + self.match(logits.amax(dim=2).transpose(0, 1))
        return out


class FeedForward(nn.Module):
    def __init__(self, channels: int):
        super().__init__()
        self.net = nn.Sequential(nn.LayerNorm(channels), nn.Linear(channels, 2 * channels), nn.ReLU(),
                                 nn.Linear(2 * channels, channels))

    def forward(self, x):
        return x + self.net(x)


class CrossAttentionLayer(nn.Module):
    """Self-attention within each shape, then cross-attention between them, then a feed-forward."""

    def __init__(self, channels: int, heads: int, match_score: bool = False):
        super().__init__()
        self.self_att = Attention(channels, heads)
        self.cross_att = Attention(channels, heads, match_score)
        self.ff = FeedForward(channels)

    def forward(self, sp, sf):
        sp, sf = self.self_att(sp, sp), self.self_att(sf, sf)
        sp, sf = self.cross_att(sp, sf), self.cross_att(sf, sp)
        return self.ff(sp), self.ff(sf)


class OverlapNet(nn.Module):
    """Per-vertex overlap logits on both shapes of a pair.

    Args:
        features: "hks", "wks", "xyz" or "hks+xyz".
        n_hks: number of HKS times, log-spaced in [hks_t_min, hks_t_max] (units: normalised area),
            and of WKS energies for "wks" (log-spaced eigenvalues in [1/hks_t_max, 1/hks_t_min], width
            2 spacings).
        width, n_blocks: DiffusionNet width and depth of the feature extractor.
        head_blocks: DiffusionNet blocks of the overlap head.
        n_attention, heads: cross-attention layers and heads.
        dropout: in the DiffusionNet MLPs.
        match_score: add each sample's best cross-attention logit per head (see :class:`Attention`).
        input_norm: standardise each input channel on each shape by its own area-weighted mean and
            deviation, and add one channel, the shape's log area (0 for the full shape in the pair's
            units, log area ratio for the partial). Without it, the large-t HKS channels are nearly
            constant on a shape but offset between the partial and the full shape by the log area
            ratio (``experiments/descriptor_robustness.py``: nearest-neighbour matching error 0.66
            with the full shape's statistics against 0.39 with each shape's own).
    """

    def __init__(self, features: str = "hks", n_hks: int = 16, hks_t_min: float = 1e-3, hks_t_max: float = 1.0,
                 width: int = 64, n_blocks: int = 4, head_blocks: int = 2, n_attention: int = 2, heads: int = 4,
                 dropout: float = 0.0, diffusion_t_min: float = 1e-3, diffusion_t_max: float = 1e-1,
                 match_score: bool = False, input_norm: bool = False):
        super().__init__()
        if features not in FEATURES:
            raise ValueError(f"features must be one of {FEATURES}, got {features!r}")
        self.features = features
        times = torch.logspace(math.log10(hks_t_min), math.log10(hks_t_max), n_hks)
        self.register_buffer("hks_times", times)
        energies = torch.linspace(math.log(1.0 / hks_t_max), math.log(1.0 / hks_t_min), n_hks)
        self.register_buffer("wks_energies", energies, persistent=False)  # old checkpoints load as before
        self.wks_sigma = 2.0 * float(energies[1] - energies[0]) if n_hks > 1 else 1.0
        self.input_norm = bool(input_norm)
        c_in = {"hks": n_hks, "wks": n_hks, "xyz": 3, "hks+xyz": n_hks + 3}[features] + self.input_norm
        self.extractor = DiffusionNet(c_in, width, width, n_blocks, dropout, diffusion_t_min, diffusion_t_max)
        self.attention = nn.ModuleList(CrossAttentionLayer(width, heads, match_score) for _ in range(n_attention))
        self.head = DiffusionNet(2 * width, 1, width, head_blocks, dropout, diffusion_t_min, diffusion_t_max)

    def input_features(self, xyz, evals, evecs):
        parts = []
        if "hks" in self.features:
            parts.append(hks(evals, evecs, self.hks_times))
        if "wks" in self.features:
            parts.append(wks(evals, evecs, self.wks_energies, self.wks_sigma))
        if "xyz" in self.features:
            parts.append(xyz)
        return torch.cat(parts, dim=1) if len(parts) > 1 else parts[0]

    def _extract(self, xyz, mass, evals, evecs, rows, cols, gx, gy):
        x = self.input_features(xyz, evals, evecs)
        if self.input_norm:
            x = standardised(x, mass)
        return self.extractor(x, mass, evals, evecs, rows, cols, gx, gy)

    def forward(self, xyz_p, mass_p, evals_p, evecs_p, rows_p, cols_p, gx_p, gy_p, samples_p, knn_p, knnw_p,
                xyz_f, mass_f, evals_f, evecs_f, rows_f, cols_f, gx_f, gy_f, samples_f, knn_f, knnw_f):
        """Logits (n_partial,), (n_full,). Per shape: :data:`SHAPE_INPUTS`, shapes as in
        :mod:`mmpartial.models.diffusionnet`; ``samples`` (S,) int64, ``knn`` (n, 3) int64 into
        ``samples``, ``knn_w`` (n, 3)."""
        out = self.features_and_logits(xyz_p, mass_p, evals_p, evecs_p, rows_p, cols_p, gx_p, gy_p, samples_p, knn_p,
                                       knnw_p, xyz_f, mass_f, evals_f, evecs_f, rows_f, cols_f, gx_f, gy_f, samples_f,
                                       knn_f, knnw_f)
        return out[2], out[3]

    def features_and_logits(self, xyz_p, mass_p, evals_p, evecs_p, rows_p, cols_p, gx_p, gy_p, samples_p, knn_p,
                            knnw_p, xyz_f, mass_f, evals_f, evecs_f, rows_f, cols_f, gx_f, gy_f, samples_f, knn_f,
                            knnw_f):
        """(extractor features (n_p, W), (n_f, W), logits (n_p,), (n_f,)); arguments as :meth:`forward`."""
        fp = self._extract(xyz_p, mass_p, evals_p, evecs_p, rows_p, cols_p, gx_p, gy_p)
        ff = self._extract(xyz_f, mass_f, evals_f, evecs_f, rows_f, cols_f, gx_f, gy_f)
        sp, sf = fp.index_select(0, samples_p), ff.index_select(0, samples_f)
        for layer in self.attention:
            sp, sf = layer(sp, sf)
        ap = (sp[knn_p] * knnw_p[:, :, None]).sum(dim=1)
        af = (sf[knn_f] * knnw_f[:, :, None]).sum(dim=1)
        lp = self.head(torch.cat([fp, ap], 1), mass_p, evals_p, evecs_p, rows_p, cols_p, gx_p, gy_p)
        lf = self.head(torch.cat([ff, af], 1), mass_f, evals_f, evecs_f, rows_f, cols_f, gx_f, gy_f)
        return fp, ff, lp[:, 0], lf[:, 0]

    def forward_pair(self, pair: dict, features: bool = False):
        """Logits from a dict with keys ``<name>_p`` / ``<name>_f`` for each name in :data:`SHAPE_INPUTS`."""
        args = [pair[f"{n}_p"] for n in SHAPE_INPUTS] + [pair[f"{n}_f"] for n in SHAPE_INPUTS]
        return self.features_and_logits(*args) if features else self(*args)
