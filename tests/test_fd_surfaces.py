"""Analytic test surfaces shared by the finite-difference tests, with exact derivatives.

Each surface: ``r(a1, a2) -> (x, y, z)`` and ``exact(a1, a2) -> dict`` with r, r1, r2, r11, r12,
r22 (each (..., 3)), on a parametric domain. Its own tests check the closed-form derivatives
against Richardson-extrapolated differences, so a typo here cannot hide an error in the code.
"""

import numpy as np
import pytest

R_SPHERE, R_CYL = 1.5, 0.8


def _stack(*c):
    c = np.broadcast_arrays(*c)
    return np.stack(c, axis=-1)


def sphere(a1, a2):
    R = R_SPHERE
    return R * np.cos(a2) * np.cos(a1), R * np.cos(a2) * np.sin(a1), R * np.sin(a2)


def sphere_exact(a1, a2):
    R, c1, s1, c2, s2 = R_SPHERE, np.cos(a1), np.sin(a1), np.cos(a2), np.sin(a2)
    z = 0 * a1
    return {
        "r": R * _stack(c2 * c1, c2 * s1, s2),
        "r1": R * _stack(-c2 * s1, c2 * c1, z),
        "r2": R * _stack(-s2 * c1, -s2 * s1, c2),
        "r11": R * _stack(-c2 * c1, -c2 * s1, z),
        "r12": R * _stack(s2 * s1, -s2 * c1, z),
        "r22": R * _stack(-c2 * c1, -c2 * s1, -s2),
    }


def cylinder(a1, a2):
    R = R_CYL
    return R * np.sin(a1 / R), a2 + 0 * a1, R * (1 - np.cos(a1 / R))


def cylinder_exact(a1, a2):
    R = R_CYL
    c, s = np.cos(a1 / R), np.sin(a1 / R)
    z, o = 0 * a1 + 0 * a2, 1 + 0 * a1 + 0 * a2
    return {
        "r": _stack(*cylinder(a1, a2)),
        "r1": _stack(c, z, s),
        "r2": _stack(z, o, z),
        "r11": _stack(-s / R, z, c / R),
        "r12": _stack(z, z, z),
        "r22": _stack(z, z, z),
    }


def saddle(a1, a2):
    return a1 + 0 * a2, a2 + 0 * a1, a1**2 - a2**2


def saddle_exact(a1, a2):
    z, o = 0 * a1 + 0 * a2, 1 + 0 * a1 + 0 * a2
    return {
        "r": _stack(*saddle(a1, a2)),
        "r1": _stack(o, z, 2 * a1 + z),
        "r2": _stack(z, o, -2 * a2 + z),
        "r11": _stack(z, z, 2 * o),
        "r12": _stack(z, z, z),
        "r22": _stack(z, z, -2 * o),
    }


# name -> (callable, exact derivatives, a1 range, a2 range)
SURFACES = {
    "sphere": (sphere, sphere_exact, (0.0, 1.0), (-0.5, 0.5)),
    "cylinder": (cylinder, cylinder_exact, (0.0, 1.0), (0.0, 1.0)),
    "saddle": (saddle, saddle_exact, (-0.5, 0.5), (-0.5, 0.5)),
}


def exact_geometry(d):
    """G (..., 2, 2), B (..., 2, 2), H, K from exact derivatives (eq. 5-13)."""
    t = (d["r1"], d["r2"])
    rr = {(0, 0): d["r11"], (0, 1): d["r12"], (1, 0): d["r12"], (1, 1): d["r22"]}
    a = np.cross(d["r1"], d["r2"])
    n = a / np.linalg.norm(a, axis=-1, keepdims=True)
    G = np.stack([np.stack([np.sum(t[i] * t[j], -1) for j in range(2)], -1) for i in range(2)], -2)
    B = np.stack([np.stack([np.sum(n * rr[i, j], -1) for j in range(2)], -1) for i in range(2)], -2)
    det = G[..., 0, 0] * G[..., 1, 1] - G[..., 0, 1] ** 2
    H = (G[..., 0, 0] * B[..., 1, 1] - 2 * G[..., 0, 1] * B[..., 0, 1] + G[..., 1, 1] * B[..., 0, 0]) / (2 * det)
    K = (B[..., 0, 0] * B[..., 1, 1] - B[..., 0, 1] ** 2) / det
    return {"G": G, "B": B, "H": H, "K": K, "n": n}


def slope(h, err):
    """Fitted log-log slope of err against h."""
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


def _num(f, a1, a2, p, q, h=1e-3):
    """d^(p+q) f / da1^p da2^q by Richardson-extrapolated central differences."""

    def d(step):
        if (p, q) == (1, 0):
            return (f(a1 + step, a2) - f(a1 - step, a2)) / (2 * step)
        if (p, q) == (0, 1):
            return (f(a1, a2 + step) - f(a1, a2 - step)) / (2 * step)
        if (p, q) == (2, 0):
            return (f(a1 + step, a2) - 2 * f(a1, a2) + f(a1 - step, a2)) / step**2
        if (p, q) == (0, 2):
            return (f(a1, a2 + step) - 2 * f(a1, a2) + f(a1, a2 - step)) / step**2
        return (
            f(a1 + step, a2 + step) - f(a1 + step, a2 - step) - f(a1 - step, a2 + step) + f(a1 - step, a2 - step)
        ) / (4 * step**2)

    return (4 * d(h / 2) - d(h)) / 3


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_exact_derivatives_match_differences(name):
    fun, exact, r1, r2 = SURFACES[name]
    rng = np.random.default_rng(3)
    a1 = rng.uniform(*r1, size=7)
    a2 = rng.uniform(*r2, size=7)
    f = lambda x, y: np.stack(fun(x, y), axis=-1)  # noqa: E731
    d = exact(a1, a2)
    assert np.allclose(d["r"], f(a1, a2), atol=1e-14)
    for key, pq in {"r1": (1, 0), "r2": (0, 1), "r11": (2, 0), "r12": (1, 1), "r22": (0, 2)}.items():
        assert np.allclose(d[key], _num(f, a1, a2, *pq), atol=1e-6), key
