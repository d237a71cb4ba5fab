"""Contact: rigid obstacles, the collision proxy, the IPC barrier, step bounds and friction.

See docs/contact.md. ``Problem(shell, ..., contact=Contact([Plane(...)], dhat=0.5))``.
"""

from .meshobstacle import MeshObstacle
from .model import Contact, ObstacleContact
from .obstacles import Box, Cylinder, Obstacle, Plane, Sphere, rigid_motion
from .proxy import Proxy

__all__ = [
    "Contact",
    "ObstacleContact",
    "Obstacle",
    "Plane",
    "Sphere",
    "Cylinder",
    "Box",
    "MeshObstacle",
    "rigid_motion",
    "Proxy",
]
