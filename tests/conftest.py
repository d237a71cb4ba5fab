import os

import numpy as np
import pytest

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")


def fitted_rate(h, err):
    """Slope of log(err) against log(h), least squares over all refinements."""
    h = np.asarray(h, dtype=float)
    err = np.asarray(err, dtype=float)
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)
