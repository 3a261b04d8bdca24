"""Particle layouts of 2D domains: ring layout of a disc, Delaunay barycentres, perturbation.

Measured (seed 0) and asserted:

===========================  ==========  ==========  ==============
layout                       radial      Delaunay    asserted
===========================  ==========  ==========  ==============
N, R = 0.1 (dx 5.9e-4 /      89,727      74,288      within 1 % of
6.5e-4)                                              pi R^2 / dx^2
sum(V) / area - 1, disc      ~1e-16      -1.63e-5    radial 1e-13;
                                         (-1.6e-3,   Delaunay: the
                                         R = 0.01)   polygon deficit
min NN distance / dx         0.87        0.56-0.66   > 0.4
mean NN distance / dx        1.00        0.83-0.84   within 25 %
CoV of sqrt(V)               0.004       0.06-0.09   < 0.15
===========================  ==========  ==========  ==============

The Delaunay mean nearest-neighbour distance is below dx by construction: the
barycentres of a hexagonal lattice's triangles form a honeycomb whose nearest
neighbours are s / sqrt(3) = 0.877 dx apart.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from sphale_cli.layouts.delaunay import (
    GENERATOR_SPACING_FACTOR,
    delaunay_barycentres,
    disc_area_deficit,
    disc_boundary_count,
    generator_points,
    perturbed,
)
from sphale_cli.layouts.domains import Disc, Rectangle
from sphale_cli.layouts.radial import radial, ring_counts

DX_RADIAL = 5.9e-4
DX_DELAUNAY = 6.5e-4
SMALL_DISC = Disc((0.3, -0.2), 0.01)
RECTANGLE = Rectangle((-0.01, 0.02), (0.02, 0.04))


def nearest_neighbour_distances(positions: np.ndarray) -> np.ndarray:
    d, _ = cKDTree(positions).query(positions, k=2)
    return d[:, 1]


# --------------------------------------------------------------------------- domains


def test_rectangle_geometry():
    r = Rectangle((0, 1), (2, 4))
    assert r.lower == (0.0, 1.0) and r.upper == (2.0, 4.0)
    assert r.area == 6.0
    assert r.bounds == [[0.0, 2.0], [1.0, 4.0]]
    assert r.bounding_box() == r
    inside = r.contains([[0, 1], [1, 2], [2, 4], [-1e-9, 2], [1, 4.1]])
    assert inside.tolist() == [True, True, True, False, False]
    assert r.contains([1.0, 2.0]).shape == (1,)


def test_disc_geometry():
    d = Disc((1, -1), 2)
    assert d.area == pytest.approx(4 * math.pi, rel=1e-15)
    assert d.bounding_box() == Rectangle((-1, -3), (3, 1))
    inside = d.contains([[1, -1], [3, -1], [1, 1.0 + 1e-9], [2.5, 0.5]])
    assert inside.tolist() == [True, True, False, False]


@pytest.mark.parametrize(
    "make",
    [
        lambda: Rectangle((0, 0), (0, 1)),
        lambda: Rectangle((0, 0), (1, -1)),
        lambda: Rectangle((0, 0), (1, math.inf)),
        lambda: Disc((0, 0), 0),
        lambda: Disc((0, 0), -1),
        lambda: Disc((0, math.nan), 1),
    ],
)
def test_invalid_domains_rejected(make):
    with pytest.raises(ValueError):
        make()


def test_domains_are_frozen():
    with pytest.raises(AttributeError):
        Disc((0, 0), 1).radius = 2.0


# --------------------------------------------------------------------------- radial


def test_radial_rings_are_exact():
    R, dx = SMALL_DISC.radius, DX_RADIAL
    positions, volumes = radial(SMALL_DISC, dx)
    K = round(R / dx)
    h = R / K
    counts = ring_counts(K)
    assert counts[:5].tolist() == [3, 9, 16, 22, 28]
    assert len(positions) == counts.sum()

    rel = positions - np.asarray(SMALL_DISC.centre)
    radius = np.hypot(rel[:, 0], rel[:, 1])
    ring = np.repeat(np.arange(K), counts)
    np.testing.assert_allclose(radius, (ring + 0.5) * h, rtol=0, atol=1e-12 * R)
    assert radius.max() == pytest.approx(R - h / 2, rel=1e-12)

    # equally spaced angles; odd rings rotated by half a spacing
    theta = np.arctan2(rel[:, 1], rel[:, 0])
    start = 0
    for k, n in enumerate(counts):
        t = np.sort(np.mod(theta[start : start + n], 2 * np.pi))
        np.testing.assert_allclose(np.diff(t), 2 * np.pi / n, atol=1e-9)
        np.testing.assert_allclose(t[0], (k % 2) * np.pi / n, atol=1e-9)
        # volume = annulus area / n_k
        np.testing.assert_allclose(
            volumes[start : start + n], np.pi * h * h * (2 * k + 1) / n, rtol=1e-14
        )
        start += n


@pytest.mark.parametrize("radius", [0.01, 0.02, 0.05, 0.1])
def test_radial_volumes_sum_exactly(radius):
    disc = Disc((0.0, 0.0), radius)
    positions, volumes = radial(disc, DX_RADIAL)
    assert volumes.sum() == pytest.approx(disc.area, rel=1e-13)
    assert np.all(disc.contains(positions))


def test_radial_count_full_size():
    disc = Disc((0.0, 0.0), 0.1)
    positions, _ = radial(disc, DX_RADIAL)
    assert len(positions) == 89_727  # K = 169 rings
    assert len(positions) / (disc.area / DX_RADIAL**2) == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize("radius, dx", [(0.01, 5.9e-4), (0.02, 5.9e-4), (0.013, 4e-4), (0.03, 1e-3)])
def test_radial_scaling_and_spacing(radius, dx):
    disc = Disc((0.1, 0.2), radius)
    positions, volumes = radial(disc, dx)
    # N ~ area / dx^2 up to the rounding of K = R / dx
    assert len(positions) * dx**2 / disc.area == pytest.approx(1.0, abs=0.05)
    nn = nearest_neighbour_distances(positions)
    assert nn.min() > 0.8 * dx  # measured 0.86-0.89
    assert nn.mean() / dx == pytest.approx(1.0, abs=0.05)  # measured 0.99-1.03
    local = np.sqrt(volumes)
    assert local.std() / local.mean() < 0.02  # measured 0.004


def test_radial_tiny_disc_has_one_ring():
    positions, volumes = radial(Disc((0, 0), 1.0), 10.0)
    assert len(positions) == 3
    assert volumes.sum() == pytest.approx(math.pi, rel=1e-14)


def test_radial_rejects_bad_spacing():
    with pytest.raises(ValueError):
        radial(SMALL_DISC, 0.0)


# --------------------------------------------------------------------------- Delaunay


def test_delaunay_disc_area_is_inscribed_polygon():
    positions, volumes = delaunay_barycentres(SMALL_DISC, DX_DELAUNAY)
    deficit = 1.0 - volumes.sum() / SMALL_DISC.area
    expected = disc_area_deficit(SMALL_DISC, DX_DELAUNAY)
    assert deficit == pytest.approx(expected, rel=1e-9)
    s = GENERATOR_SPACING_FACTOR * DX_DELAUNAY
    # O(s^2 / R^2): ~ s^2 / (6 R^2) = 1.6e-3 here
    assert 0.0 < deficit < 1.05 * s**2 / (6 * SMALL_DISC.radius**2)
    assert np.all(SMALL_DISC.contains(positions))


@pytest.mark.parametrize("rect", [RECTANGLE, Rectangle((0, 0), (1, 1))])
def test_delaunay_rectangle_area_to_round_off(rect):
    dx = DX_DELAUNAY if rect is RECTANGLE else 0.01
    positions, volumes = delaunay_barycentres(rect, dx)
    assert volumes.sum() == pytest.approx(rect.area, rel=1e-12)
    assert np.all(rect.contains(positions))
    assert len(positions) * dx**2 / rect.area == pytest.approx(1.0, abs=0.03)


def test_delaunay_count_full_size():
    disc = Disc((0.0, 0.0), 0.1)
    positions, volumes = delaunay_barycentres(disc, DX_DELAUNAY)
    assert len(positions) / (disc.area / DX_DELAUNAY**2) == pytest.approx(1.0, abs=0.01)
    assert 73_500 < len(positions) < 75_500  # 74,288 at seed 0
    assert 1.0 - volumes.sum() / disc.area == pytest.approx(
        disc_area_deficit(disc, DX_DELAUNAY), rel=1e-6
    )


@pytest.mark.parametrize(
    "domain, dx",
    [(SMALL_DISC, DX_DELAUNAY), (SMALL_DISC, DX_RADIAL), (Disc((0, 0), 0.02), DX_DELAUNAY), (RECTANGLE, DX_DELAUNAY)],
)
@pytest.mark.parametrize("seed", [0, 1])
def test_delaunay_quality(domain, dx, seed):
    positions, volumes = delaunay_barycentres(domain, dx, seed=seed)
    assert np.all(domain.contains(positions))
    assert len(positions) * dx**2 / domain.area == pytest.approx(1.0, abs=0.03)
    nn = nearest_neighbour_distances(positions)
    assert nn.min() > 0.4 * dx  # measured 0.56-0.66
    assert nn.mean() / dx == pytest.approx(1.0, abs=0.25)  # measured 0.83-0.84
    local = np.sqrt(volumes)
    assert local.mean() / dx == pytest.approx(1.0, abs=0.03)
    assert local.std() / local.mean() < 0.15  # measured 0.06-0.09


def test_delaunay_generators():
    s = GENERATOR_SPACING_FACTOR * DX_DELAUNAY
    pts = generator_points(SMALL_DISC, s, seed=0)
    n_b = disc_boundary_count(SMALL_DISC, DX_DELAUNAY)
    r = np.hypot(*(pts - np.asarray(SMALL_DISC.centre)).T)
    np.testing.assert_allclose(r[:n_b], SMALL_DISC.radius, rtol=1e-14)
    assert r[n_b:].max() <= SMALL_DISC.radius - 0.5 * s
    assert nearest_neighbour_distances(pts).min() > 0.5 * s


def test_delaunay_seeded():
    p0, v0 = delaunay_barycentres(SMALL_DISC, DX_DELAUNAY, seed=3)
    p1, v1 = delaunay_barycentres(SMALL_DISC, DX_DELAUNAY, seed=3)
    np.testing.assert_array_equal(p0, p1)
    np.testing.assert_array_equal(v0, v1)
    p2, _ = delaunay_barycentres(SMALL_DISC, DX_DELAUNAY, seed=4)
    assert p2.shape != p0.shape or not np.allclose(p2, p0)


# --------------------------------------------------------------------------- perturbed


@pytest.fixture(scope="module")
def disc_layout():
    return radial(SMALL_DISC, DX_RADIAL)


def test_perturbed_deterministic_and_seeded(disc_layout):
    positions, volumes = disc_layout
    a, va = perturbed(positions, volumes, 0.2, 7, SMALL_DISC)
    b, vb = perturbed(positions, volumes, 0.2, 7, SMALL_DISC)
    c, _ = perturbed(positions, volumes, 0.2, 8, SMALL_DISC)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    np.testing.assert_array_equal(va, volumes)
    assert va is not volumes
    np.testing.assert_array_equal(perturbed(positions, volumes, 0.0, 7, SMALL_DISC)[0], positions)


@pytest.mark.parametrize("amplitude", [0.1, 0.3, 0.8])
@pytest.mark.parametrize("which", ["radial-disc", "delaunay-disc", "delaunay-rectangle"])
def test_perturbed_bounded_and_inside(amplitude, which):
    if which == "radial-disc":
        domain = SMALL_DISC
        positions, volumes = radial(domain, DX_RADIAL)
    else:
        domain = SMALL_DISC if which == "delaunay-disc" else RECTANGLE
        positions, volumes = delaunay_barycentres(domain, DX_DELAUNAY)
    moved, new_volumes = perturbed(positions, volumes, amplitude, 11, domain)
    np.testing.assert_array_equal(new_volumes, volumes)
    assert np.all(domain.contains(moved))
    bound = amplitude * np.sqrt(volumes)
    displacement = np.linalg.norm(moved - positions, axis=1)
    assert np.all(displacement <= bound * (1 + 1e-12))

    # without the pull-back: radius fraction uniform on [0, 1), direction uniform
    free, _ = perturbed(positions, volumes, amplitude, 11, None)
    fraction = np.linalg.norm(free - positions, axis=1) / bound
    assert fraction.max() < 1.0
    assert fraction.mean() == pytest.approx(0.5, abs=0.05)
    mean_direction = np.mean((free - positions) / np.linalg.norm(free - positions, axis=1)[:, None], axis=0)
    assert np.linalg.norm(mean_direction) < 0.1
    if amplitude >= 0.8:
        assert not np.all(domain.contains(free))  # the pull-back was exercised
    # only the escaped particles are changed by the pull-back
    escaped = ~domain.contains(free)
    np.testing.assert_array_equal(moved[~escaped], free[~escaped])


def test_perturbed_pull_back_reflects():
    disc = Disc((0.0, 0.0), 1.0)
    positions = np.array([[0.95, 0.0], [0.0, -0.99], [0.5, 0.5]])
    volumes = np.full(3, 1.0)
    moved, _ = perturbed(positions, volumes, 0.2, 0, disc)
    assert np.all(disc.contains(moved))
    rect = Rectangle((0.0, 0.0), (1.0, 1.0))
    q = np.array([[0.01, 0.99], [0.5, 0.5]])
    moved, _ = perturbed(q, np.full(2, 1.0), 0.5, 2, rect)
    assert np.all(rect.contains(moved))
    assert np.all(np.linalg.norm(moved - q, axis=1) <= 0.5)


def test_perturbed_rejects_bad_input(disc_layout):
    positions, volumes = disc_layout
    with pytest.raises(ValueError):
        perturbed(positions, volumes, -0.1, 0, SMALL_DISC)
    with pytest.raises(ValueError):
        perturbed(positions, volumes[:-1], 0.1, 0, SMALL_DISC)


def test_a_jittered_lattice_moves_each_particle_within_its_own_cell():
    from sphale_cli.layouts import cartesian
    bounds, counts = [[0.0, 1.0], [0.0, 0.5]], [20, 10]
    lattice, volumes = cartesian(bounds, counts)
    moved, moved_volumes = cartesian(bounds, counts, 0.3, 4)
    again, _ = cartesian(bounds, counts, 0.3, 4)
    other, _ = cartesian(bounds, counts, 0.3, 5)
    np.testing.assert_array_equal(moved, again)
    assert not np.allclose(moved, other)
    np.testing.assert_array_equal(moved_volumes, volumes)
    np.testing.assert_array_equal(cartesian(bounds, counts, 0.0, 4)[0], lattice)
    spacing = np.array([0.05, 0.05])
    offset = np.abs(moved - lattice) / spacing
    assert offset.max() < 0.3 and offset.max() > 0.29  # every draw inside, the largest near the bound
    assert offset.mean() == pytest.approx(0.15, abs=0.02)  # uniform on [-1, 1) in each coordinate
    with pytest.raises(ValueError):
        cartesian(bounds, counts, 0.5, 0)
