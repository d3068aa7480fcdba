"""morseplan: topology-driven recovery path planning among moving obstacles.

Build a roadmap once per static scene (Vietoris-Rips complex, UOBPRM obstacle samples, a
discrete Morse function and its critical points and regions), then answer queries by
validating topologically diverse paths against moving obstacles and deflecting the blocked
segments locally. The heavy lifting happens in the Rust core (``morseplan._core``).
"""

from __future__ import annotations

from . import robots, scenes
from ._core import __version__
from ._types import BuildStats, Metrics, SpaceInfo, Tried
from .errors import ConfigError, InternalError, MorseplanError, ObstacleError, OutputError, QueryError, RoadmapFileError, RobotError, SceneError
from .execution import Execution
from .geometry import Box, Capsule, Cylinder, Mesh, Placed, Sphere, pose
from .obstacles import MovingBody, MovingObstacles
from .online import OnlinePlanner
from .path import Path
from .planner import RecoveryPlanner, plan
from .result import Result
from .roadmap import Roadmap, Topology
from .robot import Joint, Link, Robot, model_cache_dir
from .scene import Obstacle, Scene

__all__ = [
    "__version__",
    "Box",
    "BuildStats",
    "Capsule",
    "ConfigError",
    "Cylinder",
    "Execution",
    "InternalError",
    "Joint",
    "Link",
    "Mesh",
    "Metrics",
    "MovingBody",
    "MovingObstacles",
    "MorseplanError",
    "Obstacle",
    "ObstacleError",
    "OnlinePlanner",
    "OutputError",
    "Path",
    "Placed",
    "QueryError",
    "RecoveryPlanner",
    "Result",
    "Roadmap",
    "RoadmapFileError",
    "Robot",
    "RobotError",
    "Scene",
    "SceneError",
    "SpaceInfo",
    "Sphere",
    "Topology",
    "Tried",
    "model_cache_dir",
    "plan",
    "pose",
    "robots",
    "scenes",
]
