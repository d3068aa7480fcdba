"""How fast the robot goes: the speed a timed plan uses, chosen so that every joint keeps within
its velocity limit, and the joint speeds a timed path really reaches.

The core times every motion one way: straight C-space segments at a uniform ``speed`` in the
roadmap's metric (distance sqrt(sum_i (w_i dq_i)^2)), time = length / speed. On a segment of
length L joint i moves at |dq_i| speed / L <= speed / w_i (as w_i |dq_i| <= L), so every joint
keeps within its limit v_i on every segment exactly when speed <= w_i v_i for every limited
DOF (docs/decisions.md, "Velocity limits"). ``timing="limits"`` lowers the speed to that bound
(times ``velocity_scale``); ``timing="uniform"`` uses the given speed as it is (the paper's
rule)."""

from __future__ import annotations

import math
from typing import Any, Dict, Optional, Sequence

import numpy as np

from . import _core
from .errors import ConfigError, field_error

#: Timing rules: "limits" (the speed lowered so that every joint keeps within its velocity
#: limit; the default for robots with limits) and "uniform" (the given speed as it is).
TIMINGS = ("limits", "uniform")
#: The speed used when none is given and no velocity limit decides it.
DEFAULT_SPEED: float = float(_core.PLAN_DEFAULTS["speed"])


def as_velocity_scale(v: object) -> float:
    """`velocity_scale`: a number in (0, 1]."""
    if isinstance(v, (bool, str, bytes)):  # float("0.5") would take a string
        raise field_error(ConfigError, "velocity_scale", v, "must be a number in (0, 1]")
    try:
        f = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise field_error(ConfigError, "velocity_scale", v, "must be a number in (0, 1]") from None
    if not (0.0 < f <= 1.0):  # NaN fails too
        raise field_error(ConfigError, "velocity_scale", v, "must be a number in (0, 1]")
    return f


def as_timing(v: object, robot: Any) -> str:
    """`timing`: "limits" or "uniform"; None is "limits" for a robot with a velocity limit,
    else "uniform"."""
    if v is None:
        return "limits" if bool(np.isfinite(robot.velocity_limits).any()) else "uniform"
    if not isinstance(v, str) or v not in TIMINGS:
        raise field_error(ConfigError, "timing", v, f"must be one of {', '.join(TIMINGS)}")
    return v


def speed_limit(limits: Sequence[float], weights: Sequence[float], velocity_scale: float = 1.0) -> "tuple[float, Optional[int]]":
    """(velocity_scale * min_i w_i v_i over the limited DOFs, the DOF index that binds); (inf,
    None) without limits."""
    lim = np.asarray(limits, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)
    bound = np.where(np.isfinite(lim), w * lim, np.inf)
    if not bool(np.isfinite(bound).any()):
        return math.inf, None
    k = int(np.argmin(bound))
    return float(velocity_scale * bound[k]), k


def choose_speed(robot: Any, weights: Sequence[float], speed: Optional[float], velocity_scale: float, timing: str) -> Dict[str, Any]:
    """The effective speed of a plan and how it was chosen (the metrics' ``speed``,
    ``speed_requested``, ``timing``, ``speed_limited_by``, ``velocity_scale``,
    ``velocity_limits``). `speed` is the requested speed (None: not given) and has been
    checked already; `velocity_scale` and `timing` too."""
    limits = robot.velocity_limits
    names = robot.dof_names
    limited_by = None
    if timing == "uniform":
        eff = DEFAULT_SPEED if speed is None else float(speed)
    else:
        s_lim, k = speed_limit(limits, weights, velocity_scale)
        if k is None:
            eff = DEFAULT_SPEED if speed is None else float(speed)
        elif speed is None or s_lim <= speed:
            eff, limited_by = s_lim, names[k]
        else:
            eff = float(speed)
    return {
        "speed": eff,
        "speed_requested": None if speed is None else float(speed),
        "timing": timing,
        "speed_limited_by": limited_by,
        "velocity_scale": float(velocity_scale),
        "velocity_limits": [float(x) if math.isfinite(x) else None for x in limits],
    }


def peak_joint_speed(configs: Any, times: Any, departures: Any, kinds: Sequence[str]) -> list:
    """Per DOF, the largest |dq_i| / dt over the timed path's moves (from a waypoint's
    departure to the next one's arrival; waits do not move), the shortest way round for
    wrapping angles ("angle-wrap"); inf for a move that takes no time. [] without a path."""
    q = np.asarray(configs, dtype=np.float64)
    if q.ndim != 2 or len(q) == 0 or times is None:
        return []
    dof = q.shape[1]
    if len(q) < 2:
        return [0.0] * dof
    arr = np.asarray(times, dtype=np.float64)
    dep = arr if departures is None or len(departures) == 0 else np.asarray(departures, dtype=np.float64)
    dq = np.abs(np.diff(q, axis=0))
    wrap = np.array([k == "angle-wrap" for k in kinds], dtype=bool)
    if wrap.any():
        d = dq[:, wrap] % (2 * np.pi)
        dq[:, wrap] = np.minimum(d, 2 * np.pi - d)
    dt = arr[1:] - dep[:-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.where(dq > 0, dq / np.where(dt > 0, dt, 0.0)[:, None], 0.0)
    return [float(x) for x in v.max(axis=0)]
