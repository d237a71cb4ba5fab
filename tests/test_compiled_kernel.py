"""The compiled point terms (cosserat_fem/fem/compiled.py) against the numpy reference.

Both backends compute the same energy, gradient and tangents, on the rectangles and on the
triangles, to round-off; the finite-difference checks of both kernels (test_perf_assembly,
test_trishell) run on the default backend, the compiled one.
"""

import numpy as np
import pytest

import cosserat_fem as cf
from cosserat_fem.errors import MeshError
from cosserat_fem.fem import compiled
from cosserat_fem.fem.trishell import TriShell
from cosserat_fem.meshes import polygon

MATERIALS = {
    "simplified": cf.Material((1.0, 2.0, 1.5), (0.1, 0.2, 0.15), (0.05, 0.1, 0.08)),
    "mixed": cf.Material.isotropic(100.0, 0.3, 0.05),
}


def cylinder_patch(a1, a2):
    return np.cos(a1), np.sin(a1), a2 + 0.1 * a1 * a2


def _both(kernel, x, kind):
    out = {}
    for backend in ("numba", "numpy"):
        kernel.backend = backend
        out[backend] = kernel.assemble(x, kind=kind)
    return out["numba"], out["numpy"]


def _agree(kernel, x):
    for kind in ("exact", "gauss-newton", None):
        (E1, g1, K1), (E0, g0, K0) = _both(kernel, x, kind)
        assert abs(E1 - E0) <= 1e-12 * abs(E0)
        assert np.abs(g1 - g0).max() <= 1e-12 * np.abs(g0).max()
        if kind is not None:
            assert abs(K1 - K0).max() <= 1e-12 * abs(K0).max()
            assert abs(K1 - K1.T).max() <= 1e-12 * abs(K1).max()


def test_numba_is_the_default_backend():
    assert compiled.AVAILABLE  # numba is a core dependency: its absence here is a broken install
    shell = cf.Shell(cf.rectangle((0.0, 1.0), (0.0, 1.0), nodes=(3, 3)), MATERIALS["mixed"])
    assert shell.kernel.backend == compiled.backend() == "numba"


@pytest.mark.parametrize("name", sorted(MATERIALS))
@pytest.mark.parametrize("amplitude", [0.05, 0.4])  # near the rest shape, and far from it (large stresses)
def test_rectangles_agree_with_numpy(name, amplitude, rng):
    mesh = cf.grid([0.0, 0.3, 0.5, 1.2], [0.0, 0.4, 1.0])  # graded: per-element scaling
    shell = cf.Shell(mesh, MATERIALS[name], rest=cylinder_patch)
    x = shell.rest_dofs + amplitude * rng.normal(size=shell.dof_count) * shell.dof_scale
    _agree(shell.kernel, x)


def test_triangles_agree_with_numpy(rng):
    mesh = polygon([[0, 0], [1.0, 0], [1.0, 0.8], [0.3, 1.0]], size=0.5)
    shell = TriShell(mesh, MATERIALS["mixed"], rest=cylinder_patch)
    x = shell.rest_dofs + 0.2 * rng.normal(size=shell.dof_count) * shell.dof_scale
    _agree(shell.kernel, x)


def test_backend_is_chosen_by_the_environment(monkeypatch):
    monkeypatch.setenv("COSSERAT_KERNEL", "numpy")
    assert compiled.backend() == "numpy"
    monkeypatch.setenv("COSSERAT_KERNEL", "fortran")
    with pytest.raises(MeshError, match="COSSERAT_KERNEL must be 'numba' or 'numpy'"):
        compiled.backend()
    monkeypatch.delenv("COSSERAT_KERNEL")
    monkeypatch.setattr(compiled, "AVAILABLE", False)  # numba did not import: the numpy fallback
    assert compiled.backend() == "numpy"


def test_a_numba_that_fails_to_import_falls_back_to_numpy(monkeypatch, rng):
    import sys

    shell = cf.Shell(cf.rectangle((0.0, 1.0), (0.0, 1.0), nodes=(3, 3)), MATERIALS["mixed"], rest=cylinder_patch)
    x = shell.rest_dofs + 0.05 * rng.normal(size=shell.dof_count) * shell.dof_scale
    E, g, K = shell.assemble(x)
    monkeypatch.setattr(compiled, "_compiled", None)
    monkeypatch.setattr(compiled, "AVAILABLE", True)
    import cosserat_fem.fem

    monkeypatch.setitem(sys.modules, "numba", None)  # makes "from numba import njit" fail
    monkeypatch.setitem(sys.modules, "cosserat_fem.fem.numbakernels", None)
    monkeypatch.delattr(cosserat_fem.fem, "numbakernels", raising=False)
    with pytest.warns(UserWarning, match="numba does not import"):
        E2, g2, K2 = shell.assemble(x)
    assert not compiled.AVAILABLE and compiled.backend() == "numpy"
    assert abs(E2 - E) <= 1e-12 * abs(E) and np.abs(g2 - g).max() <= 1e-12 * np.abs(g).max()
    assert abs(K2 - K).max() <= 1e-12 * abs(K).max()
