"""Fuzz targets of morseplan's loaders, shared by the tests (tests/test_fuzz.py: hypothesis, a
few hundred examples) and the long run (benches/fuzz_loaders.py).

Each target writes a mutated copy of a small valid file (PMPL .env with its .g mesh, .g, .obj,
.robot, .query, PMPL XML, URDF, morseplan scene JSON, and URDF trees mutated in their structure:
cycles, two parents, missing links, chains beyond the link limit) into a folder, or hands a
loader something that is not a regular file (a FIFO, a directory, /dev/zero, links to them, a
file above the size limit), and loads it the way a user would, through to the core (``Scene.core()``, ``Robot.core()``). The contract: the load returns
a valid object or raises a typed morseplan error (MorseplanError, but not InternalError, which
is a caught Rust panic); any other exception, a hang or a crash breaks it."""

from __future__ import annotations

import copy
import json
import os
import random
from typing import Any, Callable, Dict, List

CUBE_G = """      1       8      12      36
      1      12
-1 -1 -1
1 -1 -1
1 1 -1
-1 1 -1
-1 -1 1
1 -1 1
1 1 1
-1 1 1
1 2 -3
1 3 -4
5 7 -6
5 8 -7
1 6 -2
1 5 -6
2 7 -3
2 6 -7
3 8 -4
3 7 -8
4 5 -1
4 8 -5
"""

CUBE_OBJ = """# a unit cube
v -1 -1 -1
v 1 -1 -1
v 1 1 -1
v -1 1 -1
v -1 -1 1
v 1 -1 1
v 1 1 1
v -1 1 1
f 1 2 3 4
f 5 8 7 6
f 1 5 6 2
f 2 6 7 3
f 3 7 8 4/4/4
f -4 -1 -5
f 1 4 8
"""

ENV = """# two blocks in a square room
Boundary Box2D [-10:10 ; -10:10]
MultiBodies 3
Passive
cube.g 3 0 0 0 0 0
Passive
cube.g -3 2 0 0 0 45 -a(None)
Active
cube.g 0 0 0 0 0 0
"""

ROBOT = """2
cube.g Planar Rotational
cube.g Joint
Connections 1
0 1 Revolute -0.5:0.5
0 0 0 0 0 0   0 2 0 0   0 0 0 0 0 0
"""

QUERY = """0 -8 -8 0.25
0 8 8 -0.5
"""

XML = """<?xml version="1.0"?>
<MotionPlanning>
  <Problem>
    <Task label="query">
      <StartConstraints><CSpaceConstraint point="-8 -8 0.25"/></StartConstraints>
      <GoalConstraints><CSpaceConstraint point="8 8 -0.5"/></GoalConstraints>
    </Task>
  </Problem>
</MotionPlanning>
"""

URDF = """<?xml version="1.0"?>
<robot name="arm">
  <link name="base"><collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <link name="upper"><collision><origin xyz="0 0 0.25" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.5"/></geometry></collision></link>
  <link name="tool"><collision><geometry><sphere radius="0.04"/></geometry></collision></link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/><origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/>
  </joint>
  <joint name="wrist" type="fixed"><parent link="upper"/><child link="tool"/><origin xyz="0 0 0.5"/></joint>
</robot>
"""

SCENE = {
    "format": "morseplan.scene/1",
    "name": "fuzz",
    "planar": True,
    "bounds": {"lower": [-10, -10, -1], "upper": [10, 10, 1]},
    "robot": {"kind": "planar_box", "size": [1, 0.5, 0.5]},
    "obstacles": [
        {"name": "wall", "shape": "box", "size": [1, 8, 2], "xyz": [0, 4, 0], "rpy_deg": [0, 0, 10]},
        {"shape": "sphere", "radius": 1.5, "xyz": [-5, -5, 0]},
        {"shape": "cylinder", "radius": 0.5, "length": 2, "xyz": [5, -5, 0]},
        {"shape": "capsule", "radius": 0.3, "length": 1},
        {"shape": "mesh", "file": "cube.g", "xyz": [5, 5, 0]},
    ],
}

#: Tokens a mutation may write: numbers at the edges, words, punctuation of the formats.
TOKENS = [
    "0",
    "-1",
    "1",
    "2",
    "12",
    "-3",
    "0.5",
    "1e308",
    "-1e308",
    "1e-300",
    "nan",
    "inf",
    "-inf",
    "999999999999",
    "18446744073709551616",
    "1" + "0" * 400,
    "abc",
    "",
    " ",
    "-",
    ":",
    ";",
    "[",
    "]",
    "(",
    ")",
    "#",
    "<",
    ">",
    "/",
    '"',
    "=",
    "\n",
    "Passive",
    "Active",
    "Joint",
    "Revolute",
    "Connections",
    "MultiBodies",
    "Boundary",
    "Box",
    "Box2D",
    "-a(None)",
    "-c(x)",
    "Planar",
    "Volumetric",
    "Rotational",
    "Fixed",
    '<link name="x"/>',
    "<joint",
    'type="continuous"',
    "</robot>",
    "null",
    "true",
    "{}",
    "[]",
    "{",
    "}",
    ",",
]


def mutate_text(text: str, rng: random.Random, ops: int) -> str:
    """`ops` random edits of a text: delete, duplicate or swap lines, replace or insert a
    token, cut a span, truncate."""
    for _ in range(ops):
        lines = text.split("\n")
        op = rng.randrange(7)
        if op == 0 and lines:
            del lines[rng.randrange(len(lines))]
        elif op == 1 and lines:
            i = rng.randrange(len(lines))
            lines.insert(i, lines[i])
        elif op == 2 and len(lines) > 1:
            i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == 3:
            words = text.split(" ")
            words[rng.randrange(len(words))] = rng.choice(TOKENS)
            text = " ".join(words)
            continue
        elif op == 4:
            i = rng.randrange(len(text) + 1)
            text = text[:i] + rng.choice(TOKENS) + text[i:]
            continue
        elif op == 5 and text:
            i = rng.randrange(len(text))
            text = text[:i] + text[i + rng.randrange(1, 40) :]
            continue
        elif op == 6:
            text = text[: rng.randrange(len(text) + 1)]
            continue
        text = "\n".join(lines)
    return text


def _json_value(rng: random.Random, depth: int = 0) -> Any:
    kinds = ["null", "bool", "int", "bigint", "float", "str", "list", "dict"] if depth < 3 else ["null", "bool", "int", "float", "str"]
    k = rng.choice(kinds)
    if k == "null":
        return None
    if k == "bool":
        return rng.random() < 0.5
    if k == "int":
        return rng.choice([0, 1, -1, 3, 7, 2**31, -(2**63)])
    if k == "bigint":
        return rng.choice([2**64, 10**40, -(10**30), 10**400])
    if k == "float":
        return rng.choice([0.0, -0.0, 1e-300, 1e308, -2.5, float("nan"), float("inf")])
    if k == "str":
        return rng.choice(["", "box", "mesh", "planar_box", "urdf", "x", "cube.g", "../nowhere", "1"])
    if k == "list":
        return [_json_value(rng, depth + 1) for _ in range(rng.randrange(5))]
    return {rng.choice(["shape", "size", "radius", "kind", "file", "lower", "upper", "xyz", "name", "links"]): _json_value(rng, depth + 1) for _ in range(rng.randrange(4))}


def _paths(doc: Any, prefix: tuple = ()) -> List[tuple]:
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _paths(v, prefix + (i,))
    return out


def mutate_json(doc: Any, rng: random.Random, ops: int) -> Any:
    """`ops` structural edits: a value anywhere replaced by a random JSON value, a key deleted,
    or an element duplicated."""
    doc = copy.deepcopy(doc)
    for _ in range(ops):
        path = rng.choice(_paths(doc))
        if not path:
            doc = _json_value(rng)
            continue
        parent = doc
        for k in path[:-1]:
            parent = parent[k]
        key = path[-1]
        op = rng.randrange(3)
        if op == 0:
            parent[key] = _json_value(rng)
        elif op == 1:
            del parent[key]
        elif isinstance(parent, list):
            parent.insert(key, copy.deepcopy(parent[key]))
        else:
            parent[key] = copy.deepcopy(parent)
    return doc


def _write(folder: str, name: str, text: str) -> str:
    path = os.path.join(folder, name)
    with open(path, "w", encoding="utf-8", errors="surrogatepass") as fh:
        fh.write(text)
    return path


def _env(folder: str, rng: random.Random, ops: int) -> Any:
    import morseplan as mp

    _write(folder, "cube.g", CUBE_G if rng.random() < 0.7 else mutate_text(CUBE_G, rng, 1))
    return mp.Scene.from_pmpl(_write(folder, "s.env", mutate_text(ENV, rng, ops))).core()


def _mesh(name: str, seed_text: str) -> Callable[[str, random.Random, int], Any]:
    def target(folder: str, rng: random.Random, ops: int) -> Any:
        import morseplan as mp
        from morseplan import pmpl

        mesh = pmpl.read_mesh(_write(folder, name, mutate_text(seed_text, rng, ops)))
        scene = mp.Scene([-10, -10, -10], [10, 10, 10])
        scene.add_mesh("m", mesh)
        return scene.core()

    return target


def _robot(folder: str, rng: random.Random, ops: int) -> Any:
    import morseplan as mp

    _write(folder, "cube.g", CUBE_G)
    return mp.Robot.from_pmpl(_write(folder, "r.robot", mutate_text(ROBOT, rng, ops))).core()


def _query(folder: str, rng: random.Random, ops: int) -> Any:
    from morseplan import pmpl

    return pmpl.read_query(_write(folder, "q.query", mutate_text(QUERY, rng, ops)), 3)


def _xml(folder: str, rng: random.Random, ops: int) -> Any:
    from morseplan import pmpl

    return pmpl.read_xml_query(_write(folder, "q.xml", mutate_text(XML, rng, ops)), 3)


def _urdf(folder: str, rng: random.Random, ops: int) -> Any:
    import morseplan as mp

    return mp.Robot.from_urdf(_write(folder, "r.urdf", mutate_text(URDF, rng, ops))).core()


def _scene_json(folder: str, rng: random.Random, ops: int) -> Any:
    from morseplan import scenefile

    _write(folder, "cube.g", CUBE_G)
    if rng.random() < 0.7:
        text = json.dumps(mutate_json(SCENE, rng, ops))
    else:
        text = mutate_text(json.dumps(SCENE, indent=1), rng, ops)
    scene, robot, _ = scenefile.load(_write(folder, "s.json", text))
    return scene.core(), robot.core()


def _tree_urdf(rng: random.Random, ops: int) -> str:
    """A URDF of a random tree of links (a chain when short), then `ops` structural edits: a
    joint's parent made its own child, a cycle (a joint from a descendant back up), a second
    parent joint, a joint naming a missing link, a link dropped, a chain beyond the link
    limit (INPUT_LIMITS["max_links"]; chains within it stay short: a robot of hundreds of
    links takes seconds to build, a cost that is not the loader's), or a new leaf (valid)."""
    n = rng.randrange(1, 12)
    links = [f"l{i}" for i in range(n)]
    joints = [(f"j{i}", f"l{rng.randrange(i)}", f"l{i}") for i in range(1, n)]
    for _ in range(ops):
        op = rng.randrange(7)
        k = len(joints)
        if op == 0 and links:
            c = rng.choice(links)
            joints.append((f"self{k}", c, c))
        elif op == 1 and len(links) > 1:
            a, b = sorted(rng.sample(range(len(links)), 2))
            joints.append((f"back{k}", links[b], links[a]))  # from a later link back up
        elif op == 2 and len(links) > 2:
            c = rng.choice(links[1:])
            joints.append((f"second{k}", rng.choice([x for x in links if x != c]), c))
        elif op == 3:
            joints.append((f"missing{k}", rng.choice(links + ["nowhere"]), rng.choice(["ghost", *links])))
        elif op == 4 and links:
            del links[rng.randrange(len(links))]
        elif op == 5:
            from morseplan._validate import INPUT_LIMITS

            m = INPUT_LIMITS["max_links"] + 1 + rng.randrange(1500)
            links = [f"c{i}" for i in range(m)]
            joints = [(f"cj{i}", f"c{i}", f"c{i + 1}") for i in range(m - 1)]
        elif op == 6 and links:  # a valid edit: a new leaf
            links.append(f"leaf{k}")
            joints.append((f"leafj{k}", rng.choice(links[:-1]), links[-1]))
    body = "".join(f'<link name="{x}"><collision><geometry><sphere radius="0.05"/></geometry></collision></link>' for x in links)
    body += "".join(f'<joint name="{j}" type="revolute"><parent link="{a}"/><child link="{b}"/><origin xyz="0 0 0.1"/><limit lower="-1" upper="1"/></joint>' for j, a, b in joints)
    return f'<?xml version="1.0"?>\n<robot name="tree">{body}</robot>\n'


def _urdf_structure(folder: str, rng: random.Random, ops: int) -> Any:
    import morseplan as mp

    return mp.Robot.from_urdf(_write(folder, "tree.urdf", _tree_urdf(rng, ops))).core()


def _loaders(folder: str) -> Dict[str, Callable[[str], Any]]:
    """Every loader of a user file, by name, as a call on a path (the scene file and meshes
    it needs beside it)."""
    import morseplan as mp
    from morseplan import pmpl, scenefile, viewer

    house = mp.scenes.load("house")
    return {
        "roadmap": lambda p: mp.Roadmap.load(p, house.scene, house.robot),
        "scene-json": lambda p: scenefile.load(p),
        "urdf": lambda p: mp.Robot.from_urdf(p).core(),
        "srdf": lambda p: mp.Robot.from_urdf(_write(folder, "base.urdf", '<robot name="r"><link name="base"/></robot>'), srdf=p),
        "urdf-mesh": lambda p: mp.Robot.from_urdf(
            _write(folder, "mesh.urdf", f'<robot name="r"><link name="base"><collision><geometry><mesh filename="{p}"/></geometry></collision></link></robot>')
        ).core(),
        "env": lambda p: mp.Scene.from_pmpl(p).core(),
        "robot": lambda p: mp.Robot.from_pmpl(p).core(),
        "g": lambda p: pmpl.read_byu(p),
        "obj": lambda p: pmpl.read_obj(p),
        "stl": lambda p: pmpl.read_mesh(p),
        "query": lambda p: pmpl.read_query(p, 3),
        "xml": lambda p: pmpl.read_xml_query(p, 3),
        "trace": lambda p: viewer._read_json(p),
    }


def _special_file(folder: str, rng: random.Random, ops: int) -> Any:
    """A loader given what is not a regular file: a FIFO (which must not block: nothing
    writes to it), a directory, /dev/zero or a symbolic link to it or to a FIFO, a file above
    the size limit (sparse). Each must be a typed error at once; ops = 0 (the seed) gives a
    small valid file (a URDF) to the URDF loader."""
    import stat

    loaders = _loaders(folder)
    if ops == 0:
        return loaders["urdf"](_write(folder, "ok.urdf", URDF))
    name = rng.choice(sorted(loaders))
    kind = rng.choice(["fifo", "dir", "zero", "link-zero", "link-fifo", "big"])
    path = os.path.join(folder, f"special-{kind}")
    if os.path.lexists(path):
        if os.path.isdir(path) and not os.path.islink(path):
            os.rmdir(path)
        else:
            os.unlink(path)
    fifo = os.path.join(folder, "the-fifo")
    if kind in ("fifo", "link-fifo") and not (os.path.exists(fifo) and stat.S_ISFIFO(os.stat(fifo).st_mode)):
        os.mkfifo(fifo)
    if kind == "fifo":
        path = fifo
    elif kind == "dir":
        os.mkdir(path)
    elif kind == "zero":
        path = "/dev/zero"
    elif kind == "link-zero":
        os.symlink("/dev/zero", path)
    elif kind == "link-fifo":
        os.symlink(fifo, path)
    else:
        from morseplan._core import LIMIT_DEFAULTS
        from morseplan._validate import INPUT_LIMITS

        with open(path, "wb") as fh:
            fh.truncate((LIMIT_DEFAULTS["max_memory_bytes"] if name == "roadmap" else INPUT_LIMITS["max_input_file_bytes"]) + 1)
    return loaders[name](path)


TARGETS: Dict[str, Callable[[str, random.Random, int], Any]] = {
    "env": _env,
    "g": _mesh("m.g", CUBE_G),
    "obj": _mesh("m.obj", CUBE_OBJ),
    "robot": _robot,
    "query": _query,
    "xml": _xml,
    "urdf": _urdf,
    "scene-json": _scene_json,
    "urdf-structure": _urdf_structure,
    "special-file": _special_file,
}


def seeds_load(folder: str) -> None:
    """Every target's unmutated seed loads (the fuzzing starts from valid files)."""
    for target in TARGETS.values():
        target(folder, _NoMutation(), 0)


class _NoMutation(random.Random):
    def random(self) -> float:  # keep the unmutated seed files
        return 0.0


def run_one(target: str, folder: str, rng: random.Random, ops: int) -> str:
    """Run one execution; returns "ok" or "typed", raises on a broken contract."""
    from morseplan.errors import InternalError, MorseplanError

    try:
        TARGETS[target](folder, rng, ops)
        return "ok"
    except InternalError:
        raise
    except MorseplanError:
        return "typed"
