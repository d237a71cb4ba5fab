"""The finite-difference reference must stay an independent code path: it may not import the
finite-element package, the FEM strain kernel or the shared geometry kernel."""

import ast
import pathlib

import cosserat_fem.fd

FORBIDDEN = ("cosserat_fem.fem", "cosserat_fem.strain")
FORBIDDEN_NAMES = {("cosserat_fem.geometry", "surface_geometry")}
PACKAGE = pathlib.Path(cosserat_fem.fd.__file__).parent


def _imports(path):
    """(module, imported name or None) of every import in a file, relative ones resolved."""
    tree = ast.parse(path.read_text(), filename=str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(alias.name, None) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = "cosserat_fem.fd".split(".")[: 3 - node.level]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            out += [(module, alias.name) for alias in node.names]
            # "from .. import fem" imports the package cosserat_fem.fem
            out += [(f"{module}.{alias.name}", None) for alias in node.names]
    return out


def test_fd_package_has_files():
    assert len(list(PACKAGE.glob("*.py"))) >= 5


def test_fd_imports_no_forbidden_module():
    bad = []
    for path in sorted(PACKAGE.glob("*.py")):
        for module, name in _imports(path):
            if any(module == f or module.startswith(f + ".") for f in FORBIDDEN):
                bad.append(f"{path.name}: {module}")
            if (module, name) in FORBIDDEN_NAMES or module == "cosserat_fem.geometry.surface_geometry":
                bad.append(f"{path.name}: {module}.{name}")
    assert not bad, f"forbidden imports in cosserat_fem.fd: {bad}"


def test_checker_detects_a_forbidden_import(tmp_path):
    # the parser itself must catch every spelling, or the test above proves nothing
    probe = tmp_path / "probe.py"
    probe.write_text("from ..fem.shell import Shell\nfrom .. import strain\nfrom ..geometry import surface_geometry\n")
    found = _imports(probe)
    assert ("cosserat_fem.fem.shell", "Shell") in found
    assert ("cosserat_fem.strain", None) in found
    assert ("cosserat_fem.geometry", "surface_geometry") in found
