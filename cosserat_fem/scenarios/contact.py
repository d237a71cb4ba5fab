"""Scenario files: ``[[obstacles]]`` and ``[contact]`` -> obstacles and a Contact.

The keys are the Python arguments of the obstacles (``cosserat_fem.contact``), plus ``type``,
``name`` and the prescribed motion (``velocity``, ``angular_velocity``, ``about``), and
``support = true`` for an obstacle that is the scenario's support (the table; informative: with
``[contact] support = "held"`` the scenario runs as the paper did, held nodes and no contact).
"""

from __future__ import annotations

from pathlib import Path

from ..errors import CosseratError, ScenarioError
from .schema import Fields

__all__ = ["obstacle_entry", "contact_entry", "OBSTACLE_KEYS"]

_MOTION = {"velocity", "angular_velocity", "about"}
_COMMON = {"type", "name", "mu", "support"} | _MOTION
OBSTACLE_KEYS = {
    "plane": {"point", "normal"},
    "sphere": {"center", "radius"},
    "cylinder": {"center", "radius", "height", "rounding", "depth"},
    "box": {"center", "half_size", "height", "rounding", "depth"},
    "mesh": {"file", "scale", "translate"},
}


def _mesh_file(name, base):
    """A mesh obstacle's file: absolute, or relative to the scenario file's folder, else to the
    package's scenarios folder (where the built-in scenarios' meshes/ are: a file written by
    ``cosserat-fem show`` still finds ``meshes/ball.obj``). A file found nowhere is named at the
    first of these places when it is read."""
    path = Path(name)
    if path.is_absolute():
        return path
    here = Path(base).parent if base and Path(base).parent.is_dir() and Path(base).is_file() else None
    shipped = Path(__file__).parent / path
    if here is None or (not (here / path).exists() and shipped.exists()):
        return shipped
    return here / path


def obstacle_entry(path, spec, base=None):
    """A validated ``[[obstacles]]`` entry -> (make() -> obstacle, support flag); base: the
    scenario file (relative mesh files are read from its folder)."""
    kind = Fields(path, {"type": spec.get("type")} if "type" in spec else {}, {"type"}).choice(
        "type", tuple(OBSTACLE_KEYS), required=True
    )
    f = Fields(path, spec, _COMMON | OBSTACLE_KEYS[kind])
    mu = f.number("mu", default=0.0, low=0.0)
    name = f.text("name", default=f"{path} ({kind})")
    support = bool(f.choice("support", (True, False), default=False))
    motion = None
    if any(f.has(k) for k in _MOTION):
        from ..contact import rigid_motion

        v = f.vector("velocity", 3, default=[0.0, 0.0, 0.0])
        w = f.vector("angular_velocity", 3, default=[0.0, 0.0, 0.0])
        c = f.vector("about", 3, default=[0.0, 0.0, 0.0])
        motion = rigid_motion(v, w, c)
    if kind == "plane":
        args = {
            "point": f.vector("point", 3, default=[0.0, 0.0, 0.0]),
            "normal": f.vector("normal", 3, default=[0.0, 0.0, 1.0]),
        }
    elif kind == "sphere":
        args = {
            "center": f.vector("center", 3, required=True),
            "radius": f.number("radius", required=True, low=0.0, low_open=True),
        }
    elif kind == "mesh":
        args = {
            "file": _mesh_file(f.text("file", required=True), base),
            "scale": f.number("scale", default=1.0, low=0.0, low_open=True),
            "translate": f.vector("translate", 3, default=[0.0, 0.0, 0.0]),
        }
    else:
        args = {"center": f.vector("center", 2, required=True)}
        if kind == "cylinder":
            args["radius"] = f.number("radius", required=True, low=0.0, low_open=True)
        else:
            args["half_size"] = f.vector("half_size", 2, required=True, positive=True)
        args["height"] = f.number("height", default=0.0)
        args["rounding"] = f.number("rounding", default=0.0, low=0.0)
        args["depth"] = f.number("depth", default=None, low=0.0, low_open=True)

    def make():
        from .. import contact as c

        cls = {"plane": c.Plane, "sphere": c.Sphere, "cylinder": c.Cylinder, "box": c.Box, "mesh": c.MeshObstacle}[kind]
        try:
            return cls(**args, mu=mu, motion=motion, name=name)
        except CosseratError as exc:
            raise ScenarioError(f"{path}: {exc}") from None

    make()  # errors now, when the file is read
    return make, support


def contact_entry(top, dynamic):
    """The ``[contact]`` table -> dict of Contact settings, or None when absent."""
    if not top.has("contact"):
        return None
    f = top.table(
        "contact",
        {
            "dhat",
            "distance",
            "friction",
            "self",
            "stiffness",
            "eps_v",
            "offset",
            "per_element",
            "support",
            "guarantee",
            "chord_margins",
            "self_margin",
        },
    )
    if f.has("dhat") and f.has("distance"):
        raise ScenarioError("contact: give dhat or distance (the same thing), not both")
    key = "dhat" if f.has("dhat") else "distance"
    guarantee = bool(f.choice("guarantee", (True, False), default=True))
    return {
        "dhat": f.number(key, required=True, low=0.0, low_open=True),
        "self_friction": f.number("friction", default=0.0, low=0.0),
        "self_contact": bool(f.choice("self", (True, False), default=dynamic)),
        "stiffness": f.number("stiffness", default=None, low=0.0, low_open=True),
        "eps_v": f.number("eps_v", default=None, low=0.0, low_open=True),
        "offset": f.number("offset", default=0.0, low=0.0),
        "per_element": f.number("per_element", default=None, low=1, high=16, integer=True),  # None: 2, or automatic
        "guarantee": guarantee,
        # with the guarantee: the chord bound folded into the obstacles' gaps too (not only the dip)
        "chord_margins": bool(f.choice("chord_margins", (True, False), default=guarantee)),
        # with the guarantee: self-contact's chord bounds as each pair's minimum distance (docs/contact.md)
        "self_margin": bool(f.choice("self_margin", (True, False), default=False)),
        "support": f.choice("support", ("contact", "held"), default="contact"),
    }
