"""The overlap network's parts: operators against analytic truths, tensor shapes, invariances, ONNX."""
import numpy as np
import pytest
import scipy.sparse as sp
import torch

from mmpartial.mesh import Mesh
from mmpartial.models.dataset import DataSettings, PairDataset, shape_tensors, to_fine
from mmpartial.models.diffusionnet import DECAY_FLOOR, DiffusionNet, SpectralDiffusion, sparse_apply
from mmpartial.models.geometry import (compute_operators, farthest_point_sample, gradient_operator,
                                       heat_kernel_signature, rescale, tangent_frames)
from mmpartial.models.lightning import OverlapModule, balanced_bce, random_rotation, soft_dice
from mmpartial.models.overlap import SHAPE_INPUTS, OverlapNet, hks, standardised
from mmpartial.models.toy import toy_samples
from mmpartial.primitives import grid, icosphere, torus

SMALL = dict(width=16, n_blocks=2, head_blocks=1, n_attention=1, heads=2, n_hks=8)
LOSS = {"bce": 1.0, "dice": 1.0, "partial_weight": 0.5, "correspondence": 0.0}  # mappings of LossSettings fields
OPTIM = {"lr": 1e-2, "weight_decay": 0.0, "scheduler": "none"}


@pytest.fixture(scope="module")
def pairs():
    return PairDataset(toy_samples(3), DataSettings(n_full=400, n_partial=300, k=24, n_samples=48))


def test_gradient_of_linear_function_on_plane_is_exact():
    V, F = grid(12, 9, size=2.0)
    N, bx, by = tangent_frames(V, F)
    assert np.allclose(np.abs(N[:, 2]), 1) and np.allclose(np.einsum("ij,ij->i", bx, by), 0)
    rows, cols, gx, gy = gradient_operator(V, F, bx, by, reg=0.0)
    n = len(V)
    a = np.array([2.0, -3.0, 0.0])
    f = V @ a
    G = [sp.coo_matrix((g, (rows, cols)), shape=(n, n)) for g in (gx, gy)]
    grad = np.stack([G[0] @ f, G[1] @ f], 1)
    assert np.allclose(grad, np.stack([bx @ a, by @ a], 1), atol=1e-10)


def test_gradient_on_sphere_is_tangent_projection():
    V, F = icosphere(4)
    N, bx, by = tangent_frames(V, F)
    rows, cols, gx, gy = gradient_operator(V, F, bx, by)
    n = len(V)
    f = V[:, 2]  # grad on the unit sphere = e_z minus its normal part
    g3 = sp.coo_matrix((gx, (rows, cols)), shape=(n, n)) @ f
    g3 = g3[:, None] * bx + (sp.coo_matrix((gy, (rows, cols)), shape=(n, n)) @ f)[:, None] * by
    true = np.array([0, 0, 1.0]) - V[:, 2:3] * V
    assert np.median(np.linalg.norm(g3 - true, axis=1)) < 0.02


def test_rescaled_operators_match_operators_of_scaled_mesh():
    V, F = torus(24, 12)
    c = 3.7
    a, b = rescale(compute_operators(V, F, 16, 32), c), compute_operators(c * V, F, 16, 32)
    for name in ("mass", "evals"):
        assert np.allclose(a[name], b[name], rtol=1e-8, atol=1e-12), name
    # the gradient as a 3D vector does not depend on the (arbitrary) tangent frame
    n, f = len(V), np.random.default_rng(0).normal(size=len(V))

    def grad3(o):
        G = [sp.coo_matrix((o[g], (o["grad_rows"], o["grad_cols"])), shape=(n, n)) @ f for g in ("grad_x", "grad_y")]
        return G[0][:, None] * o["basis_x"] + G[1][:, None] * o["basis_y"]

    assert np.allclose(grad3(a), grad3(b), atol=1e-8)
    # eigenvectors up to sign (the torus has multiplicities: compare spanned projections on mode 0)
    assert np.allclose(np.abs(a["evecs"][:, 0]), np.abs(b["evecs"][:, 0]), atol=1e-6)
    assert np.allclose((b["mass"][:, None] * b["evecs"] ** 2).sum(0), 1, atol=1e-8)


def test_farthest_points_are_spread_and_interpolation_weights_sum_to_one():
    V, F = icosphere(3)
    idx = farthest_point_sample(V, 12)
    assert len(np.unique(idx)) == 12
    d = np.linalg.norm(V[idx][:, None] - V[idx][None], axis=2) + 10 * np.eye(12)
    assert d.min() > 0.6  # greedy FPS: half-optimal at worst (icosahedron spacing 1.05); random ~0.3
    ops = compute_operators(V, F, 8, 12)
    assert np.allclose(ops["knn_w"].sum(1), 1) and ops["knn"].max() < 12


def test_sparse_apply_matches_scipy():
    rng = np.random.default_rng(0)
    n, nnz = 30, 200
    rows, cols, vals = rng.integers(n, size=nnz), rng.integers(n, size=nnz), rng.normal(size=nnz)
    x = rng.normal(size=(n, 5))
    ref = sp.coo_matrix((vals, (rows, cols)), shape=(n, n)) @ x
    out = sparse_apply(torch.tensor(rows), torch.tensor(cols), torch.tensor(vals), torch.tensor(x), n)
    assert np.allclose(out.numpy(), ref)


def test_spectral_diffusion_matches_float64_heat_kernel_without_subnormals():
    """Long times on high frequencies: exp(-lambda t) underflows through float32's subnormal range;
    the layer gives exact zeros there (subnormals make CPU matrix products slow) and the float64
    heat kernel elsewhere."""
    V, F = icosphere(2)
    ops = compute_operators(V, F, 32, 8)
    evals = np.linspace(0.0, 110.0, 32)  # with t = 1, factors from 1 down to exp(-110), past 1.2e-38
    rng = np.random.default_rng(0)
    x = rng.normal(size=(V.shape[0], 6))
    layer = SpectralDiffusion(6)
    with torch.no_grad():
        layer.time.fill_(1.0)
    ref = ops["evecs"] @ ((ops["evecs"].T @ (ops["mass"][:, None] * x)) * np.exp(-evals)[:, None])
    args = [torch.tensor(a, dtype=torch.float32) for a in (x, ops["mass"], evals, ops["evecs"])]
    out = layer(*args)
    assert np.allclose(out.detach().numpy(), ref, atol=1e-5)
    tiny = torch.finfo(torch.float32).tiny
    spec = (args[3].T @ (args[1][:, None] * args[0])) * torch.exp(-args[2][:, None] * layer.time[None, :])
    assert ((spec != 0) & (spec.abs() < tiny)).any()  # the plain formula makes subnormals here ...
    assert DECAY_FLOOR > 1e3 * tiny  # ... the layer's floor keeps every nonzero factor normal


def test_hks_matches_numpy_reference():
    V, F = icosphere(2)
    ops = compute_operators(V, F, 16, 8)
    t = np.array([0.01, 0.1, 1.0])
    ref = np.log(heat_kernel_signature(ops["evals"], ops["evecs"], t) + 1e-6)
    out = hks(torch.tensor(ops["evals"]), torch.tensor(ops["evecs"]), torch.tensor(t))
    assert np.allclose(out.numpy(), ref)


def test_standardised_inputs_have_zero_area_weighted_mean_unit_deviation_and_the_log_area():
    rng = np.random.default_rng(0)
    x = torch.tensor(rng.normal(3.0, 2.0, (50, 4)))
    mass = torch.tensor(rng.uniform(0.1, 1.0, 50))
    y = standardised(x, mass)
    w = (mass / mass.sum())[:, None]
    assert y.shape == (50, 5)
    assert torch.allclose((w * y[:, :4]).sum(0), torch.zeros(4, dtype=y.dtype), atol=1e-10)
    assert torch.allclose((w * y[:, :4] ** 2).sum(0), torch.ones(4, dtype=y.dtype), atol=1e-4)
    assert torch.allclose(y[:, 4], torch.log(mass.sum()).expand(50))
    # an offset and a scale of a channel (the partial's large-t HKS against the full shape's) vanish
    assert torch.allclose(standardised(2.5 * x + 7.0, mass)[:, :4], y[:, :4], atol=1e-4)


def test_tensor_shapes_through_the_model(pairs):
    pair = pairs[0]
    n_p, n_f = pair["xyz_p"].shape[0], pair["xyz_f"].shape[0]
    k, S = 24, 48
    assert pair["evecs_p"].shape == (n_p, k) and pair["evals_f"].shape == (k,)
    assert pair["samples_f"].shape == (S,) and pair["knn_p"].shape == (n_p, 3)
    assert pair["target_f"].shape == (n_f,) and pair["fine_idx"].shape == (pair["fine_gt"].shape[0], 3)
    net = OverlapNet(**SMALL)
    feats = net.input_features(pair["xyz_f"], pair["evals_f"], pair["evecs_f"])
    assert feats.shape == (n_f, 8)
    seen = {}
    hooks = [net.extractor.register_forward_hook(lambda m, i, o: seen.setdefault("extractor", []).append(o.shape)),
             net.attention[0].register_forward_hook(lambda m, i, o: seen.setdefault("attention", []).append(
                 (o[0].shape, o[1].shape))),
             net.head.register_forward_hook(lambda m, i, o: seen.setdefault("head", []).append(o.shape))]
    lp, lf = net.forward_pair(pair)
    for h in hooks:
        h.remove()
    assert seen["extractor"] == [(n_p, 16), (n_f, 16)]
    assert seen["attention"] == [((S, 16), (S, 16))]
    assert seen["head"] == [(n_p, 1), (n_f, 1)]
    assert lp.shape == (n_p,) and lf.shape == (n_f,)
    assert to_fine(torch.sigmoid(lf), pair["fine_idx"], pair["fine_w"]).shape == pair["fine_gt"].shape


def test_diffusionnet_is_resolution_agnostic():
    net = DiffusionNet(3, 2, width=8, n_blocks=2)
    for sub in (2, 3):
        V, F = icosphere(sub)
        m = Mesh.from_arrays(V, F)
        t = shape_tensors(m, compute_operators(V, F, 12, 16), 1.0, "")
        out = net(t["xyz"], t["mass"], t["evals"], t["evecs"], t["grad_rows"], t["grad_cols"], t["grad_x"], t["grad_y"])
        assert out.shape == (m.n_vertices, 2) and torch.isfinite(out).all()


def test_random_rotation_is_a_rotation():
    g = torch.Generator().manual_seed(0)
    for axis in ("so3", "z"):
        R = random_rotation(g, torch.float64, axis)
        assert torch.allclose(R @ R.T, torch.eye(3, dtype=torch.float64), atol=1e-12)
        assert abs(torch.det(R).item() - 1) < 1e-12


@pytest.mark.parametrize("features", ["xyz", "hks+xyz"])
def test_rotation_augmentation_keeps_loss_finite(pairs, features):
    torch.manual_seed(0)
    mod = OverlapModule({**SMALL, "features": features}, LOSS, OPTIM, {"rotation": "so3", "independent": True})
    pair = pairs[1]
    losses = []
    for _ in range(3):
        aug = mod._augment(pair)
        assert not torch.equal(aug["xyz_f"], pair["xyz_f"])
        # a rotation keeps lengths
        assert torch.allclose(aug["xyz_f"].norm(dim=1), pair["xyz_f"].norm(dim=1), atol=1e-5)
        loss, _ = mod.pair_loss(aug)
        assert torch.isfinite(loss)
        loss.backward()
        assert all(torch.isfinite(p.grad).all() for p in mod.parameters() if p.grad is not None)
        losses.append(loss.item())
    assert len(set(losses)) > 1  # xyz features see the rotation


def test_hks_model_is_rotation_invariant(pairs):
    torch.manual_seed(0)
    net = OverlapNet(**{**SMALL, "features": "hks"})
    pair = dict(pairs[0])
    lp, lf = net.forward_pair(pair)
    R = random_rotation(torch.Generator().manual_seed(1))
    pair["xyz_f"], pair["xyz_p"] = pair["xyz_f"] @ R.T, pair["xyz_p"] @ R.T
    lp2, lf2 = net.forward_pair(pair)
    assert torch.allclose(lf, lf2) and torch.allclose(lp, lp2)


def test_balanced_bce_and_dice_values():
    mass = torch.tensor([1.0, 1.0, 2.0, 4.0])
    target = torch.tensor([1.0, 1.0, 0.0, 0.0])
    zero = torch.zeros(4)
    # sigmoid(0) = 1/2 everywhere: each class carries weight 1/2, total = log 2
    assert torch.isclose(balanced_bce(zero, target, mass), torch.log(torch.tensor(2.0)))
    big = torch.tensor([20.0, 20.0, -20.0, -20.0])
    assert balanced_bce(big, target, mass) < 1e-6 and soft_dice(big, target, mass) < 1e-6
    # dice at p = 1/2: 1 - 2 * (0.5 * 2) / (0.5 * 8 + 2) = 2/3
    assert torch.isclose(soft_dice(zero, target, mass), torch.tensor(2 / 3))
    ones = torch.ones(4)  # no negatives: positives take all the weight
    assert torch.isclose(balanced_bce(zero, ones, mass), torch.log(torch.tensor(2.0)))


def test_exports_to_onnx_with_dynamic_vertex_counts(pairs, tmp_path):
    ort = pytest.importorskip("onnxruntime")
    torch.manual_seed(0)
    net = OverlapNet(**{**SMALL, "features": "hks+xyz", "match_score": True, "input_norm": True}).eval()
    names = [f"{n}_p" for n in SHAPE_INPUTS] + [f"{n}_f" for n in SHAPE_INPUTS]
    args = tuple(pairs[0][n] for n in names)
    dyn = {n: {i: f"{n}_{i}" for i in range(a.dim())} for n, a in zip(names, args)}
    path = tmp_path / "overlap.onnx"
    torch.onnx.export(net, args, str(path), input_names=names, output_names=["logit_p", "logit_f"],
                      dynamic_axes=dyn, opset_version=17, dynamo=False)
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    used = {i.name for i in sess.get_inputs()}
    for item in (pairs[0], pairs[1]):  # different vertex counts
        out = sess.run(None, {n: item[n].numpy() for n in names if n in used})
        with torch.no_grad():
            lp, lf = net.forward_pair(item)
        assert np.abs(out[1] - lf.numpy()).max() < 1e-4 and np.abs(out[0] - lp.numpy()).max() < 1e-4


def test_correspondence_targets_point_to_the_matching_full_vertex():
    from mmpartial.models.dataset import cached_decimation

    samples = toy_samples(1)  # a sphere cut, both shapes decimated
    ds = PairDataset(samples, DataSettings(n_full=450, n_partial=250, k=8, n_samples=16))
    s = samples[0]
    c = ds[0]["corr"].numpy()
    assert (c >= 0).all()
    dp, df = cached_decimation(s.partial, 250), cached_decimation(s.full, 450)
    R, *_ = np.linalg.lstsq(s.partial.V, s.full.V[s.corr], rcond=None)  # undo the toy's rotation
    dist = np.linalg.norm(dp.coarse.V @ R - df.coarse.V[c], axis=1)
    edge = np.linalg.norm(df.coarse.V[df.coarse.F[:, 0]] - df.coarse.V[df.coarse.F[:, 1]], axis=1).mean()
    assert np.median(dist) < 0.6 * edge and dist.max() < 2.5 * edge


def test_correspondence_loss_is_low_for_matching_features_and_high_for_random():
    from mmpartial.models.lightning import correspondence_loss

    g = torch.Generator().manual_seed(0)
    ff = torch.randn(200, 16, generator=g)
    corr = torch.randint(0, 200, (50,), generator=g)
    corr[:5] = -1  # unmatched partial vertices are ignored
    fp = ff[corr.clamp_min(0)]
    samples = torch.arange(50)
    good = correspondence_loss(fp, ff, samples, corr, 0.07)
    bad = correspondence_loss(torch.randn(50, 16, generator=g), ff, samples, corr, 0.07)
    assert good < 0.05 and bad > 2.0
    assert correspondence_loss(fp, ff, samples, torch.full((50,), -1), 0.07) == 0
