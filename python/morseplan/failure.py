"""Why a plan failed, as a cause a user can act on (``Result.failure``; docs/result-format.md).

The cause is the core's (``planning::Failure``: the start blocked by a body, the robot in
collision, start or goal not joined to the roadmap, a search's budget, no path, an online
back-off); this module adds what a user can do about it, the roadmap's components near the
endpoints when they are disconnected, and, for a plan that found no path, when the bodies
occupy the goal (``QueryCore.goal_occupied``: the goal's unsafe intervals from the earliest
arrival on, with the body there)."""

from __future__ import annotations

from typing import Any, Dict, Optional

import numpy as np

#: The causes, in the order they are tested.
CAUSES = (
    "start_blocked",  # a moving body hits the robot where it stands at the start time
    "goal_blocked",  # moving bodies occupy the goal from the earliest arrival on, for good (`body`, `time`)
    "start_not_connected",  # no valid edge joins the start to the roadmap
    "goal_not_connected",  # no valid edge joins the goal to the roadmap
    "disconnected",  # start and goal join different components of the roadmap
    "budget",  # a search ran out of its expansion or collision-check budget
    "no_path",  # no path among the bodies was found (within the horizon, and, for the waiting search, possibly its budget)
    "blocked",  # online: a re-recovery is backing off after a failed one
    "in_collision",  # online: the robot's configuration is in collision with the static scene
    "unknown",  # a failure message this module does not know
)

#: The neighbours of an endpoint whose components ``disconnected`` reports (the core joins an
#: endpoint to the vertices within the radius and its 16 nearest, by valid edges).
NEAREST = 16


def failure(cause: str, detail: str, body: Optional[str] = None, time: Optional[float] = None) -> Dict[str, Any]:
    return {"cause": cause, "detail": detail, "body": body, "time": time}


#: How long after the earliest arrival the goal's occupation is looked at (seconds).
GOAL_WINDOW = 300.0


def goal_blocked(first: Optional[float], spans: list, reason: str) -> Optional[Dict[str, Any]]:
    """The ``goal_blocked`` failure when bodies occupy the goal from the earliest time `first`
    the robot could arrive through the GOAL_WINDOW seconds after it (`spans`: the goal's unsafe
    intervals from then on, merged, with a body there, as ``QueryCore.goal_occupied`` gives
    them), else None."""
    # Only an occupation that lasts: one the robot could wait out may not be why it failed.
    if first is None or not spans or spans[0][0] > first + 1e-9 or spans[0][1] < first + GOAL_WINDOW - 1e-9:
        return None
    t0, _, body = spans[0]
    who = f"moving body '{body}'" if body else "a moving body"
    return failure(
        "goal_blocked",
        f"{reason}: {who} occupies the goal from t = {t0:g} s for the rest of the {GOAL_WINDOW:g} s looked at, from t = {first:g} s, the earliest the robot could arrive; plan later, or to another goal",
        body,
        float(t0),
    )


def diagnose(roadmap: Any, reason: str, cause: Optional[str], body: Optional[str] = None, time: Optional[float] = None, start: Any = None, goal: Any = None) -> Dict[str, Any]:
    """The ``failure`` dict of a failed plan on `roadmap` from `start` to `goal`: the core's
    `cause` (a name of CAUSES; None is "unknown") and its `reason`, the body at fault and
    when where there is one, and what a user can do about it."""
    n = int(roadmap._core.num_vertices)
    more = f"raise `samples` (now {n} vertices) or the connection radius so that the roadmap reaches further"
    if cause == "start_blocked":
        t = float("nan") if time is None else float(time)
        return failure(cause, f"moving body '{body}' overlaps the robot at its start at t = {t:g} s: no planner can move it; start elsewhere or later, or move that body", body, t)
    if cause == "in_collision":
        return failure(cause, f"{reason}: the robot is where no plan can start (inside a static obstacle); check its reported configuration and the scene")
    if cause == "blocked":
        return failure(cause, f"{reason}: a re-recovery is tried after a back-off (the situation has to change for it to succeed); stop the robot or keep it clear meanwhile")
    if cause == "start_not_connected":
        return failure(cause, f"{reason}: the start is in a narrow or cluttered place of the static scene; {more}")
    if cause == "goal_not_connected":
        return failure(cause, f"{reason}: the goal is in a narrow or cluttered place of the static scene; {more}")
    if cause == "disconnected":
        where = "" if start is None or goal is None else f" ({_components(roadmap, start, goal)})"
        return failure(cause, f"{reason}{where}; {more}")
    if cause == "budget":
        return failure(cause, f"{reason}: raise `max_expansions` (the search's budget)")
    if cause == "no_path":
        hint = "raise `horizon` or `max_expansions`, allow waiting (wait=True), or plan with fewer or slower bodies"
        if "fallback disabled" in reason:
            hint = "enable the space-time search (fallback=True), " + hint
        return failure(cause, f"{reason}: {hint}")
    return failure("unknown", reason)


def _components(roadmap: Any, start: np.ndarray, goal: np.ndarray) -> str:
    """The roadmap's components near the start and the goal, and how many there are."""
    comp = np.asarray(roadmap.components())
    verts = np.asarray(roadmap.vertices())
    if len(comp) == 0:
        return "the roadmap is empty"
    sizes = np.bincount(comp)
    near_s, near_g = (_nearest_components(roadmap, verts, comp, q) for q in (start, goal))

    def say(ids: np.ndarray) -> str:
        return ", ".join(f"{int(c)} ({int(sizes[c])} vertices)" for c in ids)

    return f"the roadmap has {len(sizes)} components, the largest of {int(sizes.max())} of {len(comp)} vertices; the start's {NEAREST} nearest vertices are in component {say(near_s)}, the goal's in {say(near_g)}"


def _nearest_components(roadmap: Any, verts: np.ndarray, comp: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Components of the NEAREST vertices nearest to q in the roadmap's metric (weighted,
    wrapping angles the short way round), nearest first, each once."""
    space = roadmap.space
    d = verts - np.asarray(q, dtype=np.float64)[None, :]
    wrap = np.array([k == "angle-wrap" for k in space["kinds"]], dtype=bool)
    if wrap.any():
        d[:, wrap] = d[:, wrap] - 2 * np.pi * np.floor((d[:, wrap] + np.pi) / (2 * np.pi))
    dist = np.sqrt(((d * np.asarray(space["weights"])[None, :]) ** 2).sum(axis=1))
    order = np.argsort(dist)[:NEAREST]
    _, first = np.unique(comp[order], return_index=True)
    return np.asarray(comp[order][np.sort(first)])
