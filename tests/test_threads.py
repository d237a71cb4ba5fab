"""The dense product the element kernels use (MKL's threads when MKL is loaded)."""

import numpy as np
import pytest

from cosserat_fem import threads


@pytest.mark.parametrize("shape", [(1152, 400, 160), (7, 3, 5), (1, 1, 1)])
def test_matmul_equals_numpy(shape, rng):
    m, k, n = shape
    A, B = rng.normal(size=(m, k)), rng.normal(size=(k, n))
    assert np.allclose(threads.matmul(A, B), A @ B, rtol=1e-12, atol=1e-12 * k)
    # strided views are read correctly (copied to contiguous first)
    At = rng.normal(size=(k, m)).T
    assert np.allclose(threads.matmul(At, B), At @ B, rtol=1e-12, atol=1e-12 * k)


def test_matmul_falls_back_to_numpy_for_what_it_does_not_handle(rng):
    A32, B32 = rng.normal(size=(4, 3)).astype(np.float32), rng.normal(size=(3, 2)).astype(np.float32)
    assert threads.matmul(A32, B32).dtype == np.float32
    assert threads.matmul(np.zeros((0, 3)), np.zeros((3, 2))).shape == (0, 2)
    with pytest.raises(ValueError):
        threads.matmul(np.zeros((2, 3)), np.zeros((4, 2)))
