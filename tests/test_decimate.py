"""Decimation keeps a region's area fraction: a mask moved to the coarse mesh and back covers the
same fraction of the surface area, within 0.015 (absolute) at 50 %, 25 % and 10 % of the vertices."""
import numpy as np
import pytest

from mmpartial.decimate import decimate
from mmpartial.io import read_mesh
from mmpartial.mesh import Mesh
from mmpartial.operators import lumped_mass
from mmpartial.primitives import disk, torus

TOL = 0.015


def area_fraction(V, F, mask):
    m = lumped_mass(V, F)
    return m[mask].sum() / m.sum()


def region(V):
    c = V - V.mean(axis=0)
    return (c[:, 0] > 0.3 * np.abs(c[:, 0]).max()) | (c[:, 2] > 0.25 * np.abs(c[:, 2]).max())


def _check(mesh, fraction):
    mask = region(mesh.V)
    frac = area_fraction(mesh.V, mesh.F, mask)
    assert 0.2 < frac < 0.8
    dec = decimate(mesh, fraction=fraction)
    n = dec.coarse.n_vertices
    assert abs(n - fraction * mesh.n_vertices) <= 0.02 * mesh.n_vertices
    coarse_mask = dec.mask_to_coarse(mask)
    assert coarse_mask.shape == (n,)
    assert abs(area_fraction(dec.coarse.V, dec.coarse.F, coarse_mask) - frac) < TOL
    back = dec.mask_to_fine(coarse_mask)
    assert back.shape == mask.shape
    assert abs(area_fraction(mesh.V, mesh.F, back) - frac) < TOL
    # the surface itself is kept: total area within 3 %
    assert lumped_mass(dec.coarse.V, dec.coarse.F).sum() == pytest.approx(lumped_mass(mesh.V, mesh.F).sum(), rel=0.03)
    # interpolation reproduces linear functions on the surface: x on the coarse mesh -> fine mesh
    x_fine = dec.to_coarse.interpolate(dec.coarse.V[:, 0])
    assert np.abs(x_fine - mesh.V[:, 0]).max() < 0.05 * np.ptp(mesh.V[:, 0])


@pytest.mark.parametrize("fraction", [0.5, 0.25, 0.1])
def test_closed_surface(fraction):
    _check(Mesh.from_arrays(*torus(80, 40)), fraction)


@pytest.mark.parametrize("fraction", [0.5, 0.25, 0.1])
def test_surface_with_boundary(fraction):
    _check(Mesh.from_arrays(*disk(30)), fraction)


@pytest.mark.parametrize("fraction", [0.5, 0.25, 0.1])
def test_real_shape(shrec_root, fraction):
    _check(read_mesh(shrec_root / "null" / "dog.off", quiet=True), fraction)


def test_no_decimation_is_identity():
    mesh = Mesh.from_arrays(*disk(5))
    dec = decimate(mesh, n_vertices=mesh.n_vertices + 10)
    assert dec.coarse is mesh
    mask = region(mesh.V)
    assert np.array_equal(dec.mask_to_coarse(mask), mask) and np.array_equal(dec.mask_to_fine(mask), mask)
    with pytest.raises(ValueError, match="exactly one"):
        decimate(mesh)


def test_densify_keeps_the_surface_and_the_vertices():
    from mmpartial.decimate import densify, project

    V, F = torus(24, 12)
    mesh = Mesh.from_arrays(V, F, name="torus", quiet=True)
    dense = densify(mesh, 1000)
    assert dense.n_vertices >= 1000 and dense.n_faces == 4 * mesh.n_faces   # one level: 288 -> 1152
    assert np.array_equal(dense.V[: mesh.n_vertices], mesh.V)
    assert lumped_mass(dense.V, dense.F).sum() == pytest.approx(lumped_mass(V, F).sum(), rel=1e-12)
    assert np.abs(project(dense.V, V, F).distance).max() < 1e-12         # every new vertex lies on the surface
    assert densify(mesh, mesh.n_vertices) is mesh


def test_view_working_copies_decimate_and_densify():
    from mmpartial.views import ViewConfig, ViewError, working_copies

    V, F = torus(24, 12)
    small = Mesh.from_arrays(V, F, name="torus", quiet=True)
    p, f = working_copies(small, small, ViewConfig(min_partial_vertices=500, min_full_vertices=100))
    assert p.n_vertices >= 500 and f is small
    p, f = working_copies(small, small, ViewConfig(max_partial_vertices=150, min_partial_vertices=0, min_full_vertices=0))
    assert p.n_vertices <= 160 and f is small
    with pytest.raises(ViewError, match="min_full_vertices"):
        ViewConfig(min_full_vertices=ViewConfig().max_full_vertices + 1)
