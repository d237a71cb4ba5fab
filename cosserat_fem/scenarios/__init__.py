"""The paper's scenarios as TOML files, and the loader users' own scenarios go through."""

from .build import Scenario, builtin_names, builtin_text, discretization_name, load_scenario

__all__ = ["Scenario", "builtin_names", "builtin_text", "discretization_name", "load_scenario"]
