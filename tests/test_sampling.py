"""Output fields on the refined sample grid: second-derivative fields are two-sided means on
element edges, so a symmetric shape gets symmetric fields (a point on an edge used to take one
element's value: the mean curvature of the square tablecloth was mirror-asymmetric by half its
range while the positions were symmetric to round-off)."""

import numpy as np

import cosserat_fem as cf
from cosserat_fem.output import frame_data
from cosserat_fem.sampling import sample_grid, sampled_fields
from cosserat_fem.scenarios import load_scenario


def test_fields_of_a_symmetric_drape_are_symmetric():
    scenario = load_scenario("square-tablecloth")
    shell, problem, x0 = scenario.build(nodes=(12, 12))
    state = list(problem.simulate(0.6, 0.1, every=0.6, initial=x0))[-1]
    points, _, data = frame_data(shell, state, per_element=2)
    n = int(round(np.sqrt(points.shape[0])))
    z = points[:, 2].reshape(n, n)
    assert np.abs(z - z[::-1]).max() <= 1e-10 * np.abs(z).max()  # the shape is mirror symmetric
    for name in ("mean_curvature", "gaussian_curvature", "energy_density"):
        f = data[name].reshape(n, n)
        scale = np.abs(f).max()
        assert scale > 0
        for image in (f[::-1], f[:, ::-1], f.T):
            assert np.abs(f - image).max() <= 1e-8 * scale, name


def test_points_inside_elements_keep_their_plain_values(rng):
    shell = cf.Shell(cf.rectangle((0, 2), (0, 1), nodes=(4, 3)), cf.Material(1.0, 1e-2, 1e-3))
    dofs = shell.interpolate(lambda a1, a2: (a1, a2, 0.2 * np.sin(a1) * np.cos(2 * a2)))
    dofs = dofs + 1e-3 * rng.normal(size=dofs.size)  # a state whose curvature jumps at edges
    A1, A2 = sample_grid(shell, per_element=3)
    fields = sampled_fields(shell, dofs, A1, A2)
    geo = shell.geometry(dofs, A1, A2)
    on_line = np.isin(np.round(A1, 12), np.round(shell.grid.a1[1:-1], 12)) | np.isin(
        np.round(A2, 12), np.round(shell.grid.a2[1:-1], 12)
    )
    assert on_line.any() and (~on_line).any()
    assert np.array_equal(fields["mean_curvature"][~on_line], geo.H[~on_line])
    # on the edges: the mean of the two sides, which differ there
    k = np.argwhere(on_line & ~np.isin(np.round(A2, 12), np.round(shell.grid.a2[1:-1], 12)))[0]
    a1, a2 = A1[tuple(k)], A2[tuple(k)]
    h = 1e-9 * np.diff(shell.grid.a1).min()
    left, right = (shell.geometry(dofs, np.array([a1 + s]), np.array([a2])).H[0] for s in (-h, h))
    assert abs(left - right) > 1e-6 * abs(left)
    assert np.isclose(fields["mean_curvature"][tuple(k)], 0.5 * (left + right), rtol=1e-6, atol=0)
