"""Differential geometry of interpolated analytic surfaces converges to the closed forms."""

import numpy as np
import pytest
from conftest import fitted_rate

from cosserat_fem import Material, Shell, rectangle


class Surface:
    """An analytic surface with exact derivatives (r, r_1, r_2, r_12) for interpolation."""

    def __init__(self, r, r1, r2, r12, omega):
        self.r, self.r1, self.r2, self.r12, self.omega = r, r1, r2, r12, omega

    def __call__(self, a1, a2):
        return tuple(np.moveaxis(self.r(a1, a2), -1, 0))

    def derivatives(self, a1, a2):
        return self.r(a1, a2), self.r1(a1, a2), self.r2(a1, a2), self.r12(a1, a2)


def _v(*c):
    return np.stack(np.broadcast_arrays(*c), axis=-1)


R = 2.0
sphere = Surface(
    lambda t, p: R * _v(np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)),
    lambda t, p: R * _v(np.cos(t) * np.cos(p), np.cos(t) * np.sin(p), -np.sin(t)),
    lambda t, p: R * _v(-np.sin(t) * np.sin(p), np.sin(t) * np.cos(p), 0 * t),
    lambda t, p: R * _v(-np.cos(t) * np.sin(p), np.cos(t) * np.cos(p), 0 * t),
    ((0.4, 2.4), (0.0, 2.0)),
)
cylinder = Surface(
    lambda p, z: _v(R * np.cos(p), R * np.sin(p), z),
    lambda p, z: _v(-R * np.sin(p), R * np.cos(p), 0 * p),
    lambda p, z: _v(0 * p, 0 * p, 1 + 0 * p),
    lambda p, z: _v(0 * p, 0 * p, 0 * p),
    ((0.0, 3.0), (0.0, 2.0)),
)
Rt, rt = 3.0, 1.0
torus = Surface(
    lambda u, v: _v((Rt + rt * np.cos(v)) * np.cos(u), (Rt + rt * np.cos(v)) * np.sin(u), rt * np.sin(v)),
    lambda u, v: _v(-(Rt + rt * np.cos(v)) * np.sin(u), (Rt + rt * np.cos(v)) * np.cos(u), 0 * u),
    lambda u, v: _v(-rt * np.sin(v) * np.cos(u), -rt * np.sin(v) * np.sin(u), rt * np.cos(v)),
    lambda u, v: _v(rt * np.sin(v) * np.sin(u), -rt * np.sin(v) * np.cos(u), 0 * u),
    ((0.0, 2.0), (-1.5, 1.5)),
)
saddle = Surface(
    lambda x, y: _v(x, y, x * x - y * y),
    lambda x, y: _v(1 + 0 * x, 0 * x, 2 * x),
    lambda x, y: _v(0 * x, 1 + 0 * x, -2 * y),
    lambda x, y: _v(0 * x, 0 * x, 0 * x),
    ((-1.0, 1.0), (-1.0, 1.0)),
)
polar = Surface(
    lambda r, p: _v(r * np.cos(p), r * np.sin(p), 0 * r),
    lambda r, p: _v(np.cos(p), np.sin(p), 0 * r),
    lambda r, p: _v(-r * np.sin(p), r * np.cos(p), 0 * r),
    lambda r, p: _v(-np.sin(p), np.cos(p), 0 * r),
    ((0.5, 2.0), (0.0, 2.5)),
)


def exact(name, a1, a2):
    """Closed-form H, K and Gamma^k_ij [k, i, j] (normal n = r_1 x r_2 / |r_1 x r_2|)."""
    G = np.zeros(a1.shape + (2, 2, 2))
    if name == "sphere":  # outward normal: B = -R G / R^2
        H, K = -1.0 / R + 0 * a1, 1.0 / R**2 + 0 * a1
        G[..., 0, 1, 1] = -np.sin(a1) * np.cos(a1)
        G[..., 1, 0, 1] = G[..., 1, 1, 0] = np.cos(a1) / np.sin(a1)
    elif name == "cylinder":
        H, K = -0.5 / R + 0 * a1, 0 * a1  # outward normal
    elif name == "torus":
        c = np.cos(a2)
        K = c / (rt * (Rt + rt * c))
        H = -(Rt + 2 * rt * c) / (2 * rt * (Rt + rt * c))  # outward normal
        s = np.sin(a2)
        G[..., 1, 0, 0] = (Rt + rt * c) * s / rt
        G[..., 0, 0, 1] = G[..., 0, 1, 0] = -rt * s / (Rt + rt * c)
    elif name == "saddle":
        w = 1 + 4 * a1**2 + 4 * a2**2
        K = -4 / w**2
        H = 4 * (a2**2 - a1**2) / w**1.5
        for k, f in ((0, 2 * a1), (1, -2 * a2)):
            # Gamma^k_ij = f_k f_ij / w for a Monge patch z = f(x, y), f_11 = 2, f_22 = -2
            G[..., k, 0, 0] = f * 2 / w
            G[..., k, 1, 1] = f * -2 / w
    elif name == "polar":
        H, K = 0 * a1, 0 * a1
        G[..., 0, 1, 1] = -a1
        G[..., 1, 0, 1] = G[..., 1, 1, 0] = 1 / a1
    return H, K, G


SURFACES = {"sphere": sphere, "cylinder": cylinder, "torus": torus, "saddle": saddle, "polar": polar}


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_curvatures_and_christoffel_symbols_converge(name):
    surf = SURFACES[name]
    (lo1, hi1), (lo2, hi2) = surf.omega
    rng = np.random.default_rng(1)
    a1 = rng.uniform(lo1, hi1, 300)
    a2 = rng.uniform(lo2, hi2, 300)
    He, Ke, Ge = exact(name, a1, a2)
    ns = [5, 9, 17, 33]
    errs = []
    for n in ns:
        shell = Shell(rectangle(*surf.omega, nodes=(n, n)), Material(1.0, 1.0), rest=surf)
        geo = shell.geometry(shell.rest_dofs, a1, a2)
        scale = 1.0 + np.abs(He).max() + np.abs(Ke).max()
        errs.append(
            [
                np.abs(geo.H - He).max() / scale,
                np.abs(geo.K - Ke).max() / scale,
                np.abs(geo.christoffel - Ge).max() / (1 + np.abs(Ge).max()),
                np.abs(geo.codazzi).max() / scale,
            ]
        )
    errs = np.array(errs)
    h = 1.0 / (np.array(ns) - 1)
    for col, what in enumerate(["H", "K", "Christoffel"]):
        if errs[-1, col] < 1e-10:  # exactly represented (e.g. the cylinder's K, the plane's H)
            continue
        assert fitted_rate(h, errs[:, col]) > 1.8, what
        assert errs[-1, col] < 5e-3, what
    # Inside an element the interpolant is a real smooth surface, so Mainardi-Codazzi holds to
    # round-off whatever the mesh: this checks B, its derivatives and the Christoffel symbols.
    assert errs[:, 3].max() < 1e-9


def test_curvature_jump_across_elements_converges():
    """B_ij is only piecewise smooth for a C1 surface; its jump across element edges is the
    discretisation's real incompatibility and must vanish under refinement."""
    wave = Surface(  # a Monge patch z = sin(2x) cos(y), not polynomial, not a circle
        lambda x, y: _v(x, y, np.sin(2 * x) * np.cos(y)),
        lambda x, y: _v(1 + 0 * x, 0 * x, 2 * np.cos(2 * x) * np.cos(y)),
        lambda x, y: _v(0 * x, 1 + 0 * x, -np.sin(2 * x) * np.sin(y)),
        lambda x, y: _v(0 * x, 0 * x, -2 * np.cos(2 * x) * np.sin(y)),
        ((0.0, 2.0), (0.0, 2.0)),
    )
    ns = [5, 9, 17, 33]
    jumps = []
    for n in ns:
        shell = Shell(rectangle(*wave.omega, nodes=(n, n)), Material(1.0, 1.0), rest=wave)
        a1 = shell.grid.a1[1:-1]
        a2 = np.full_like(a1, 0.3)
        eps = 1e-9
        left = shell.geometry(shell.rest_dofs, a1 - eps, a2).B
        right = shell.geometry(shell.rest_dofs, a1 + eps, a2).B
        jumps.append(np.abs(left - right).max())
    assert fitted_rate(1.0 / (np.array(ns) - 1), jumps) > 1.8


def test_numerical_differentiation_of_a_plain_callable():
    """A rest callable without exact derivatives is differentiated to ~1e-9."""
    plain = lambda t, p: sphere(t, p)  # noqa: E731  (hides .derivatives)
    grid = rectangle(*sphere.omega, nodes=(9, 9))
    a = Shell(grid, Material(1.0, 1.0), rest=plain).rest_dofs
    b = Shell(grid, Material(1.0, 1.0), rest=sphere).rest_dofs
    assert np.abs(a - b).max() < 1e-8
