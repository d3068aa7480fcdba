"""SRDF (MoveIt) planning groups, group states and locked joints, for ``Robot.from_urdf``.

A planning group chooses the joints planned for; every other movable joint is *locked*: turned
into a fixed joint whose origin absorbs its motion at the locked value (``origin @ Rot(axis, v)``
for revolute and continuous joints, ``origin @ Trans(axis * v)`` for prismatic ones; ``post``
is kept), so that the rest of the robot code sees an ordinary URDF tree with fewer DOFs.

Groups (``<group name=...>``) are made of, in any mix (MoveIt's rules):

- ``<joint name=.../>``: that joint (fixed joints are ignored: they add no DOF);
- ``<link name=.../>``: the joint whose child is that link (none for the root link);
- ``<chain base_link=... tip_link=.../>``: the joints on the tree path from base to tip (the
  base link's own parent joint is not on it when the base is an ancestor of the tip);
- ``<group name=.../>``: every joint of that group (recursively; a cycle is a RobotError).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Dict, List, Mapping, Optional, Sequence, Set, Tuple

import numpy as np

from ._validate import check_input_file
from .errors import RobotError, field_error

if TYPE_CHECKING:
    import xml.etree.ElementTree

    from .robot import Joint


@dataclass
class Group:
    """One ``<group>``: its members as written in the SRDF (names, not yet checked)."""

    name: str
    joints: List[str] = field(default_factory=list)
    links: List[str] = field(default_factory=list)
    chains: List[Tuple[str, str]] = field(default_factory=list)
    subgroups: List[str] = field(default_factory=list)


@dataclass
class GroupState:
    """One ``<group_state name=... group=...>``: joint name -> the numbers of its ``value``."""

    name: str
    group: str
    values: Dict[str, List[float]] = field(default_factory=dict)


@dataclass
class Srdf:
    path: str
    groups: Dict[str, Group] = field(default_factory=dict)
    states: List[GroupState] = field(default_factory=list)
    #: Names of the ``<virtual_joint>`` elements (a base joint the URDF does not have).
    virtual_joints: Set[str] = field(default_factory=set)


def srdf_root(path: str) -> "xml.etree.ElementTree.Element":
    """The root element of an SRDF file (RobotError for a special, oversized, unreadable or
    malformed file): the one reader of SRDF files."""
    import xml.etree.ElementTree as ET

    check_input_file("srdf", path, RobotError)
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as e:
        raise field_error(RobotError, "srdf", path, f"malformed XML: {e}") from e
    except OSError as e:
        raise field_error(RobotError, "srdf", path, f"could not be read: {e.strerror or e}") from None


def read_srdf(path: str) -> Srdf:
    """The groups, group states and virtual joints of a MoveIt SRDF file (RobotError for a
    missing or malformed file, an element without its attributes, a group defined twice or a
    group state value that is not numbers)."""
    import xml.etree.ElementTree as ET

    root = srdf_root(path)
    doc = Srdf(path)

    def attr(el: ET.Element, key: str, where: str) -> str:
        v = el.get(key)
        if not v:
            raise field_error(RobotError, where, dict(el.attrib), f"needs a non-empty {key}= attribute")
        return v

    for k, vj in enumerate(root.findall("virtual_joint")):
        doc.virtual_joints.add(attr(vj, "name", f"srdf virtual_joint[{k}]"))
    for k, g in enumerate(root.findall("group")):
        name = attr(g, "name", f"srdf group[{k}]")
        if name in doc.groups:
            raise field_error(RobotError, "srdf group", name, f"defined twice in {path}")
        grp = Group(name)
        where = f"srdf group '{name}'"
        for el in g:
            if el.tag == "joint":
                grp.joints.append(attr(el, "name", f"{where} joint"))
            elif el.tag == "link":
                grp.links.append(attr(el, "name", f"{where} link"))
            elif el.tag == "chain":
                grp.chains.append((attr(el, "base_link", f"{where} chain"), attr(el, "tip_link", f"{where} chain")))
            elif el.tag == "group":
                grp.subgroups.append(attr(el, "name", f"{where} group"))
        doc.groups[name] = grp
    for k, s in enumerate(root.findall("group_state")):
        st = GroupState(attr(s, "name", f"srdf group_state[{k}]"), attr(s, "group", f"srdf group_state[{k}]"))
        where = f"srdf group_state '{st.name}'"
        for el in s.findall("joint"):
            jn = attr(el, "name", f"{where} joint")
            raw = el.get("value")
            try:
                nums = [float(x) for x in (raw or "").split()]
            except ValueError:
                nums = []
            if not nums or not all(math.isfinite(x) for x in nums):
                raise field_error(RobotError, f"{where} joint '{jn}'.value", raw, "must be finite numbers")
            st.values[jn] = nums
        doc.states.append(st)
    return doc


def group_joints(doc: Srdf, group: str, joints: Sequence[Joint], link_names: Sequence[str]) -> List[str]:
    """The movable joints of ``group``, in the URDF's joint order (RobotError for an unknown
    group, subgroup, joint or link, a subgroup cycle, a virtual joint, a group without movable
    joints, or a mimic joint whose leader is not in the group)."""
    by_name = {j.name: j for j in joints}
    parent_joint = {j.child: j for j in joints}
    link_index = {n: i for i, n in enumerate(link_names)}
    members: Set[str] = set()

    def link(name: str, where: str) -> int:
        if name not in link_index:
            raise field_error(RobotError, where, name, f"no link of that name in the URDF{_close(name, link_names)}")
        return link_index[name]

    def up(l: int) -> List[int]:
        """Links from l up to the root, l first."""
        out = [l]
        while out[-1] in parent_joint:
            out.append(parent_joint[out[-1]].parent)
        return out

    def visit(name: str, stack: List[str]) -> None:
        if name in stack:
            cycle = stack[stack.index(name) :] + [name]
            raise field_error(RobotError, "srdf group", name, "subgroups form a cycle: " + " -> ".join(cycle))
        if name not in doc.groups:
            where = "group" if not stack else f"srdf group '{stack[-1]}' subgroup"
            raise field_error(RobotError, where, name, f"no such group in {doc.path}; groups: {sorted(doc.groups)}")
        g = doc.groups[name]
        where = f"srdf group '{name}'"
        for jn in g.joints:
            if jn in doc.virtual_joints and jn not in by_name:
                raise field_error(RobotError, f"{where} joint", jn, "is an SRDF virtual_joint (a moving base); Robot.from_urdf loads a fixed base (placed by base_pose=)")
            if jn not in by_name:
                raise field_error(RobotError, f"{where} joint", jn, f"no joint of that name in the URDF{_close(jn, list(by_name))}")
            members.add(jn)
        for ln in g.links:
            l = link(ln, f"{where} link")
            if l in parent_joint:
                members.add(parent_joint[l].name)
        for base, tip in g.chains:
            b, t = link(base, f"{where} chain base_link"), link(tip, f"{where} chain tip_link")
            ub, ut = up(b), up(t)
            common = next(x for x in ut if x in set(ub))
            for l in ut[: ut.index(common)] + ub[: ub.index(common)]:
                members.add(parent_joint[l].name)
        for sub in g.subgroups:
            visit(sub, stack + [name])

    visit(group, [])
    movable = {n for n in members if by_name[n].type != "fixed"}
    for n in sorted(movable):
        m = by_name[n].mimic
        if m is not None and m[0] not in movable:
            raise field_error(RobotError, "group", group, f"joint '{n}' mimics joint '{m[0]}', which is not in the group: add '{m[0]}' to the group (or drop '{n}')")
    if not movable:
        raise field_error(RobotError, "group", group, f"has no movable joints (members: {sorted(members)})")
    return [j.name for j in joints if j.name in movable]


def find_state(doc: Srdf, name: str) -> GroupState:
    """The group state called ``name``, or ``GROUP/NAME`` when several groups have one."""
    hits = [s for s in doc.states if s.name == name or f"{s.group}/{s.name}" == name]
    if not hits:
        names = sorted({s.name for s in doc.states})
        raise field_error(RobotError, "group_state", name, f"no such group_state in {doc.path}; group states: {names}")
    if len(hits) > 1:
        raise field_error(RobotError, "group_state", name, f"several groups have one; say which: {sorted(f'{s.group}/{s.name}' for s in hits)}")
    return hits[0]


def select(
    joints: Sequence[Joint],
    link_names: Sequence[str],
    srdf: Optional[str],
    *,
    group: Optional[str] = None,
    locked: Optional[Mapping[str, object]] = None,
    group_state: Optional[str] = None,
) -> Tuple[List[Joint], Dict[str, float]]:
    """(joints with the held ones turned fixed, {held joint name: value}) for
    ``Robot.from_urdf(group=, locked=, group_state=)``; see its docstring for the rules."""
    if group is None and locked is None and group_state is None:
        return list(joints), {}
    if group is not None and not isinstance(group, str):
        raise field_error(RobotError, "group", group, "must be a group name (a string)")
    if group_state is not None and not isinstance(group_state, str):
        raise field_error(RobotError, "group_state", group_state, "must be a group state name (a string)")
    if (group is not None or group_state is not None) and srdf is None:
        raise field_error(RobotError, "group" if group is not None else "group_state", group if group is not None else group_state, "needs srdf= (the SRDF that defines it)")
    if group_state is not None and group is None:
        raise field_error(RobotError, "group_state", group_state, "needs group=: without a group every joint not in locked is planned, so nothing would take the state's values")
    by_name = {j.name: j for j in joints}
    values = _locked_values(locked, by_name)
    doc = read_srdf(srdf) if srdf is not None and (group is not None or group_state is not None) else None
    if group is not None:
        assert doc is not None
        planned = set(group_joints(doc, group, joints, link_names))
        for n in values:
            if n in planned:
                raise field_error(RobotError, "locked", n, f"joint '{n}' is in group '{group}'; remove it from locked or choose another group")
    else:
        planned = {j.name for j in joints if j.type != "fixed" and j.mimic is None and j.name not in values}
        if not planned:
            raise field_error(RobotError, "locked", sorted(values), "locks every movable joint: nothing is left to plan")
    # Mimic joints follow their leader: planned with it, held with it.
    planned |= {j.name for j in joints if j.mimic is not None and j.type != "fixed" and j.mimic[0] in planned}
    state: Dict[str, float] = {}
    if group_state is not None:
        assert doc is not None
        st = find_state(doc, group_state)
        for jn, nums in st.values.items():
            if jn not in by_name:
                if jn in doc.virtual_joints:
                    continue  # the base: placed by base_pose=, never a joint here
                raise field_error(RobotError, f"group_state '{st.name}' joint", jn, f"no joint of that name in the URDF{_close(jn, list(by_name))}")
            j = by_name[jn]
            if j.type == "fixed" or j.mimic is not None or jn in planned:
                continue  # no DOF, follows its leader, or planned: the state has nothing to hold
            if len(nums) != 1:
                raise field_error(RobotError, f"group_state '{st.name}' joint '{jn}'.value", nums, "must be one number (a 1-DOF joint)")
            state[jn] = _check_limits(j, nums[0], f"group_state '{st.name}' joint '{jn}'")
    held: Dict[str, float] = {}
    for j in joints:
        if j.type == "fixed" or j.mimic is not None or j.name in planned:
            continue
        if j.name in values:
            held[j.name] = values[j.name]
        elif j.name in state:
            held[j.name] = state[j.name]
        else:
            lo, hi = _range_with_mimics(j, joints)
            held[j.name] = min(max(0.0, lo), hi)
    # Mimics of held joints: multiplier * value + offset, within their own limits.
    followers = [j for j in joints if j.mimic is not None and j.type != "fixed" and j.name not in planned]
    for _ in range(len(followers) + 1):
        for j in followers:
            assert j.mimic is not None
            leader, mult, off = j.mimic
            if j.name not in held and leader in held:
                v = mult * held[leader] + off
                src = f"locked['{leader}']" if leader in values else f"group_state '{group_state}' joint '{leader}'" if leader in state else leader
                if j.type != "continuous" and not j.lower - 1e-12 <= v <= j.upper + 1e-12:
                    raise field_error(RobotError, src, held[leader], f"puts mimic joint '{j.name}' (= {mult} * value + {off} = {v}) outside its limits [{j.lower}, {j.upper}]")
                held[j.name] = min(max(v, j.lower), j.upper) if j.type != "continuous" else v
    for j in followers:
        if j.name not in held:
            assert j.mimic is not None
            raise field_error(RobotError, f"urdf joint '{j.name}'.mimic", j.mimic[0], "no movable joint of that name to follow")
    return [lock_joint(j, held[j.name]) if j.name in held else j for j in joints], {j.name: held[j.name] for j in joints if j.name in held}


def lock_joint(j: Joint, value: float) -> Joint:
    """A fixed copy of joint ``j`` whose origin absorbs its motion at ``value``."""
    axis = np.asarray(j.axis, dtype=np.float64)
    norm = float(np.linalg.norm(axis))
    if not math.isfinite(norm) or norm == 0.0:
        raise field_error(RobotError, f"urdf joint '{j.name}'.axis", j.axis, "must be a non-zero vector")
    u = axis / norm
    motion = np.eye(4)
    if j.type == "prismatic":
        motion[:3, 3] = u * value
    else:
        k = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
        motion[:3, :3] = np.eye(3) + math.sin(value) * k + (1.0 - math.cos(value)) * (k @ k)
    return replace(j, type="fixed", origin=np.asarray(j.origin, dtype=np.float64) @ motion, mimic=None, locked=True)


def _locked_values(locked: Optional[Mapping[str, object]], by_name: Mapping[str, Joint]) -> Dict[str, float]:
    """``locked`` checked: movable, non-mimic joints of the URDF, finite values within limits."""
    if locked is None:
        return {}
    if not isinstance(locked, Mapping):
        raise field_error(RobotError, "locked", locked, "must be a mapping of joint name -> value")
    out: Dict[str, float] = {}
    for name, v in locked.items():
        if not isinstance(name, str):
            raise field_error(RobotError, "locked", name, "keys must be joint names (strings)")
        if name not in by_name:
            raise field_error(RobotError, "locked", name, f"no joint of that name in the URDF{_close(name, list(by_name))}")
        j = by_name[name]
        if j.type == "fixed":
            raise field_error(RobotError, "locked", name, "is a fixed joint: it has no value to lock")
        if j.mimic is not None:
            raise field_error(RobotError, "locked", name, f"mimics joint '{j.mimic[0]}': lock '{j.mimic[0]}' instead (the mimic follows it)")
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise field_error(RobotError, f"locked['{name}']", v, "must be a number")
        out[name] = _check_limits(j, float(v), f"locked['{name}']")
    return out


def _check_limits(j: Joint, v: float, where: str) -> float:
    if not math.isfinite(v):
        raise field_error(RobotError, where, v, "must be a finite number")
    if j.type != "continuous" and not j.lower <= v <= j.upper:
        raise field_error(RobotError, where, v, f"outside joint '{j.name}''s limits [{j.lower}, {j.upper}]")
    return v


def _range_with_mimics(j: Joint, joints: Sequence[Joint]) -> Tuple[float, float]:
    """The values of ``j`` that keep it and the joints mimicking it within their limits (the
    joint's own limits when no value does: the mimic check then names the mimic)."""
    lo, hi = (-math.inf, math.inf) if j.type == "continuous" else (j.lower, j.upper)
    nlo, nhi = lo, hi
    for m in joints:
        if m.mimic is None or m.mimic[0] != j.name or m.type in ("fixed", "continuous") or m.mimic[1] == 0:
            continue
        _, mult, off = m.mimic
        a, b = sorted(((m.lower - off) / mult, (m.upper - off) / mult))
        nlo, nhi = max(nlo, a), min(nhi, b)
    return (nlo, nhi) if nlo <= nhi else (lo, hi)


def _close(name: str, names: Sequence[str]) -> str:
    near = difflib.get_close_matches(name, names, n=3)
    return f" (did you mean {', '.join(repr(n) for n in near)}?)" if near else ""
