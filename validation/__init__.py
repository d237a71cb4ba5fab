"""The validation suite of cosserat-fem: ``python -m validation [--quick]``.

Runs FD (the paper's scheme, three border variants) against FEM on the paper's scenarios, both
against published benchmarks (Kirchhoff plates, the roll-up), the cost to 1 % accuracy, the
border artefact (D4 symmetry), the mesh invariance of eta, xi, phi, the Mainardi-Codazzi
residual over time and the effect of phi, and writes ``validation/report/README.md`` with
tables and PNG figures. Each check prints one line (name, measured number, tolerance,
PASS/FAIL); the command exits non-zero if any check fails. ``bench_newton.py`` is a separate
benchmark, not part of the suite.
"""

__all__ = ["main"]


def main(argv=None):
    from .__main__ import main as _main

    return _main(argv)
