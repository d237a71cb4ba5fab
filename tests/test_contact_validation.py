"""The validation section 'contact' covers every built-in scenario with contact (a new one must be
added to its full-mode list, validation/__main__.py)."""

import tomllib

from cosserat_fem.scenarios import builtin_names, builtin_text


def test_the_full_validation_counts_crossings_on_every_builtin_scenario_with_contact():
    import importlib

    main = importlib.import_module("validation.__main__")
    with_contact = {n for n in builtin_names() if {"obstacles", "contact"} & set(tomllib.loads(builtin_text(n)))}
    listed = {name for name, _, _ in main.CONFIG["full"]["contact"]["crossings"]}
    assert with_contact == listed, (sorted(with_contact - listed), sorted(listed - with_contact))
