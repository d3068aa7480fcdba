"""Typed dictionaries of the results morseplan returns (see docs/result-format.md)."""

from __future__ import annotations

import sys
from typing import Dict, List

if sys.version_info >= (3, 11):
    from typing import NotRequired, TypedDict
else:  # pragma: no cover - older Pythons
    from typing_extensions import NotRequired, TypedDict


class BuildStats(TypedDict):
    """``Roadmap.build_stats``: timings (seconds) and counts of a build."""

    sampling_s: float
    complex_s: float
    obstacle_points_s: float
    morse_s: float
    regions_s: float
    build_time_s: float
    sample_attempts: int
    candidate_edges: int
    collision_checks: int
    radius: float
    radius_auto: bool


class SpaceInfo(TypedDict):
    """``Roadmap.space``: per-DOF kinds ("linear", "angle", "angle-wrap"), bounds, metric
    weights and validation resolution."""

    kinds: List[str]
    lower: List[float]
    upper: List[float]
    weights: List[float]
    resolution: List[float]


class Tried(TypedDict):
    """What a planner did with one ranked diverse path."""

    index: int
    valid: bool
    deflected_length: "float | None"
    density: "float | None"


class Smoothing(TypedDict):
    """``Result.metrics["smoothing"]``: what smoothing did to a plan."""

    length_before: float
    arrival_before: float
    shortcuts: int
    collision_checks: int


class Metrics(TypedDict):
    """``Result.metrics`` (docs/result-format.md)."""

    query_time_s: float
    prepare_time_s: float
    repair_time_s: float
    build_time_s: float
    length: float
    original_length: float
    max_deflection: float
    collision_checks: int
    paths_tried: int
    expansions: int
    obstacles: int
    wait: bool
    arrival_time_s: float
    wait_time_s: float
    speed: float
    speed_requested: "float | None"
    timing: str
    speed_limited_by: "str | None"
    velocity_scale: float
    velocity_limits: "List[float | None]"
    peak_joint_speed: List[float]
    acceleration_limits: NotRequired["List[float | None] | None"]
    peak_joint_acceleration: NotRequired[List[float]]
    smoothing: NotRequired["Smoothing | None"]
    smoothing_time_s: NotRequired[float]
    winding_numbers: NotRequired[Dict[str, float]]
    winding_change: NotRequired[Dict[str, int]]
