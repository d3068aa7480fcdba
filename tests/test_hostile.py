"""Issue #24: the second hostile round, each finding with the test that reproduces it.

By subject: outputs that are standard output or standard error, path options given as empty
strings, the command line's exit codes and one-line errors, terminal escapes in user text,
URDF loading (xacro namespaces, package paths, empty geometry, non-finite origins, joint
indices), scene files (duplicate and unknown keys), PMPL queries, configurations (real
numbers only), roadmap parameters, moving bodies, loaders' file errors, pictures and
animations, and the test suite's own skip reasons."""

from __future__ import annotations

import builtins
import errno
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import morseplan as mp
from morseplan import cli, pmpl, scenefile
from morseplan.errors import ConfigError, ObstacleError, QueryError, RoadmapFileError, RobotError, SceneError, printable
from morseplan.robot import Joint, Link

HERE = os.path.dirname(os.path.abspath(__file__))
ENV = dict(os.environ, PYTHONPATH=os.path.dirname(os.path.dirname(mp.__file__)))
HOUSE = os.path.join(os.path.dirname(mp.__file__), "data", "house.json")


def _morseplan(args, **kw):
    """Run the command line in a subprocess (its own standard output and error)."""
    return subprocess.run([sys.executable, "-m", "morseplan", *args], env=ENV, timeout=300, **kw)


def _cli(args, capsys):
    code = cli.main(args)
    out, err = capsys.readouterr()
    assert "Traceback" not in err, err
    return code, out, err


@pytest.fixture(scope="module")
def small(house):
    """A small House roadmap (1000 samples)."""
    return mp.Roadmap.build(house.scene, house.robot, samples=1000, seed=3)


def _house_doc(**changes):
    with open(HOUSE) as fh:
        d = json.load(fh)
    d.update(changes)
    return d


# ----------------------------------------------------------------------------- outputs that are standard output or standard error


@pytest.mark.parametrize(
    "stream, flag, path",
    [
        ("stdout", "--json", "/dev/stdout"),
        ("stdout", "--json", "/proc/self/fd/1"),
        ("stdout", "--trace", "/dev/fd/1"),
        ("stderr", "--trace", "/dev/stderr"),
        ("stderr", "--json", "/dev/fd/2"),
        ("stdout", "--json", "{out}"),  # the redirected file's own path
    ],
)
def test_an_output_that_is_stdout_or_stderr_is_refused_and_the_file_kept(tmp_path, stream, flag, path):
    """`--json /dev/stdout` with stdout redirected to a file replaced that file (the rename of
    an atomic write) and lost the report printed there."""
    if not path.startswith("{") and not os.path.exists(path):
        pytest.skip(f"{path} does not exist on this system")
    out, err = tmp_path / "out.txt", tmp_path / "err.txt"
    out.write_text("earlier report\n")
    err.write_text("earlier errors\n")
    target = path.format(out=out)
    with open(out, "a") as fo, open(err, "a") as fe:
        inode = (os.fstat(fo.fileno()).st_ino, os.fstat(fe.fileno()).st_ino)
        proc = _morseplan(["run", "house", "--samples", "300", flag, target], stdout=fo, stderr=fe)
    assert proc.returncode == cli.EXIT_INPUT
    text = err.read_text()
    lines = text.splitlines()[1:]
    assert len(lines) == 1 and lines[0].startswith("morseplan: error: ") and flag in lines[0], text
    assert ("standard output" if stream == "stdout" else "standard error") in lines[0], text
    assert out.read_text().startswith("earlier report\n")
    assert err.read_text().startswith("earlier errors\n")
    assert (os.stat(out).st_ino, os.stat(err).st_ino) == inode, "the redirected file was replaced"


def test_other_outputs_still_work_with_stdout_in_a_file(tmp_path):
    out = tmp_path / "out.txt"
    with open(out, "w") as fo:
        proc = _morseplan(["run", "house", "--samples", "300", "--json", str(tmp_path / "r.json")], stdout=fo, stderr=subprocess.PIPE)
    assert proc.returncode in (0, 1), proc.stderr
    assert "morseplan house" in out.read_text() and (tmp_path / "r.json").exists()


@pytest.mark.parametrize(
    "args",
    [
        ["run", "house", "--json", ""],
        ["run", "house", "--trace", ""],
        ["run", "house", "--plot", ""],
        ["run", "house", "--animate", ""],
        ["run", "house", "--roadmap", ""],
        ["run", "x.env", "--robot", "", "--query", "q.query"],
        ["run", "x.env", "--robot", "r.robot", "--query", ""],
        ["run", ""],
        ["build", "house", "--out", ""],
        ["show", "house", "--topology", ""],
        ["show", "house", "--topology", "t.png", "--roadmap", ""],
        ["view", ""],
    ],
)
def test_empty_path_options_are_refused(args, capsys, monkeypatch, tmp_path):
    """`--roadmap ""` built a roadmap instead, `--json ""` wrote nothing and said nothing."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as e:
        cli.main(args)
    err = capsys.readouterr().err
    assert e.value.code == cli.EXIT_INPUT
    assert err.count("\n") == 1 and err.startswith("morseplan: error: ") and "empty string" in err, err
    assert not list(tmp_path.iterdir())


# ----------------------------------------------------------------------------- command line: exit codes and one-line errors


def test_usage_errors_are_one_line_with_a_hint(capsys):
    """argparse printed its whole usage block; the README promises `morseplan: error: ...`."""
    for args, hint in ((["run", "house", "--bogus"], "morseplan run --help"), (["run", "house", "--seed", "x"], "morseplan run --help"), (["nope"], "morseplan --help"), ([], "morseplan --help")):
        with pytest.raises(SystemExit) as e:
            cli.main(args)
        err = capsys.readouterr().err
        assert e.value.code == cli.EXIT_INPUT, args
        assert err.count("\n") == 1 and err.startswith("morseplan: error: ") and f"try '{hint}'" in err, err


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="/dev/full (a device that is always full) does not exist here")
def test_a_full_stdout_is_an_output_error_not_a_traceback():
    proc = _morseplan(["run", "house", "--samples", "300", "--obstacles", "2"], stdout=open("/dev/full", "w"), stderr=subprocess.PIPE)
    err = proc.stderr.decode()
    assert proc.returncode == cli.EXIT_OUTPUT, err
    assert err.count("\n") == 1 and "standard output could not be written" in err, err


def test_a_closed_stdout_is_a_quiet_exit_1():
    """`morseplan scenes >&-` printed a traceback; now it ends as a closed pipe does."""
    for args in (["scenes"], ["run", "house", "--samples", "300"]):
        proc = _morseplan(args, stderr=subprocess.PIPE, preexec_fn=lambda: os.close(1))
        err = proc.stderr.decode()
        assert proc.returncode == cli.EXIT_BROKEN_PIPE, err
        assert err == "", err


def test_wait_counts_are_plural_only_when_several():
    assert cli._count_of(1, "wait") == "1 wait"
    assert cli._count_of(0, "wait") == "0 waits" and cli._count_of(3, "wait") == "3 waits"


# ----------------------------------------------------------------------------- terminal escapes in user text


def test_printable_escapes_control_characters():
    assert printable("plain name, é ü 漢") == "plain name, é ü 漢"
    assert printable("a\x1b[2Jb\nmorseplan: error: forged\r\u202e\x7f") == "a\\x1b[2Jb\\nmorseplan: error: forged\\r\\u202e\\x7f"


def test_error_messages_escape_names():
    """An obstacle named with an escape sequence and a newline reached the terminal raw (a
    cleared screen, a forged second error line)."""
    s = mp.Scene([0, 0], [10, 10], planar=True)
    robot = mp.Robot.planar_box([1, 1, 1])
    evil = "body\x1b[2J\nmorseplan: error: forged"
    with pytest.raises(ObstacleError) as e:
        mp.MovingObstacles(s, [mp.MovingBody(evil, robot, [[1, 1, 0], [2, 2, 0]], [0, 1], repeat="sideways")])
    msg = str(e.value)
    assert "\x1b" not in msg and "\n" not in msg and "\\x1b[2J\\n" in msg, msg
    assert e.value.field is not None and evil in e.value.field  # the field keeps the real name


def test_the_cli_escapes_names_it_prints(tmp_path, capsys):
    doc = _house_doc()
    doc["robot"] = dict(doc["robot"], name="bot\x1b]0;pwned\x07\nmorseplan: error: forged")
    doc["name"] = "house\x1b[31m"
    path = tmp_path / "evil.json"
    path.write_text(json.dumps(doc))
    code, out, err = _cli(["run", str(path), "--samples", "300"], capsys)
    assert code in (0, 1), err
    assert "\x1b" not in out and "\x07" not in out and "\x1b" not in err
    assert not [line for line in out.splitlines() if line.startswith("morseplan: error")], out
    assert "bot\\x1b]0;pwned\\x07\\nmorseplan: error: forged" in out
    doc["obstacles"][0] = {"name": "wall", "shape": "sphere", "radius": 1, "colour\x1b[2J\nmorseplan: error: forged": 1}
    path.write_text(json.dumps(doc))
    code, out, err = _cli(["run", str(path), "--samples", "300"], capsys)
    assert code == cli.EXIT_INPUT and "\x1b" not in err and err.count("\n") == 1 and "unknown key" in err, err


# ----------------------------------------------------------------------------- URDF: xacro, package paths, geometry, origins, joints


def _urdf(tmp_path, body, name="r.urdf", ns=""):
    p = tmp_path / name
    p.write_text(f'<robot name="r"{ns}>{body}</robot>')
    return p


@pytest.mark.parametrize("uri", ["http://www.ros.org/wiki/xacro", "http://ros.org/wiki/xacro", "http://wiki.ros.org/xacro", "https://wiki.ros.org/xacro/", "http://www.ros.org/wiki/xacro#"])
def test_every_xacro_namespace_spelling_is_refused(tmp_path, uri):
    """Only one spelling was refused: with the others the file loaded with its xacro parts
    dropped (here: the link the macro would make)."""
    p = _urdf(tmp_path, '<xacro:macro name="m"><link name="a"/></xacro:macro><link name="base"/>', ns=f' xmlns:xacro="{uri}"')
    with pytest.raises(RobotError, match="unexpanded xacro") as e:
        mp.Robot.from_urdf(p)
    assert e.value.field == "urdf"
    p = _urdf(tmp_path, '<link name="base" xacro:foo="1"/>', ns=f' xmlns:xacro="{uri}"')
    with pytest.raises(RobotError, match="unexpanded xacro"):
        mp.Robot.from_urdf(p)


def test_other_namespaces_are_not_xacro(tmp_path):
    p = _urdf(tmp_path, '<link name="base"><x:note>ok</x:note></link>', ns=' xmlns:x="http://example.com/xacrobat"')
    assert len(mp.Robot.from_urdf(p).links) == 1


def _package(tmp_path):
    import trimesh

    pkg = tmp_path / "share" / "my_robot"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "meshes").mkdir()
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    box.export(pkg / "meshes" / "link.stl")
    box.export(tmp_path / "outside.stl")
    return pkg


def _mesh_link(filename):
    return f'<link name="base"><collision><geometry><mesh filename="{filename}"/></geometry></collision></link>'


@pytest.mark.parametrize(
    "uri", ["package://my_robot/../../outside.stl", "package://my_robot/meshes/../../../outside.stl", "package://my_robot//etc/hostname", "package://../outside.stl", "package://my_robot/.."]
)
def test_package_paths_that_leave_the_package_are_refused(tmp_path, uri):
    """package://pkg/../../x.stl loaded a file from outside the package."""
    pkg = _package(tmp_path)
    p = _urdf(pkg / "urdf", _mesh_link(uri))
    with pytest.raises(RobotError) as e:
        mp.Robot.from_urdf(p)
    assert e.value.field == "urdf link 'base'.mesh.filename" and e.value.value == uri, str(e.value)


@pytest.mark.parametrize("uri", ["package://my_robot/meshes/link.stl", "package://my_robot/meshes/../meshes/link.stl", "../meshes/link.stl", "file://../../../outside.stl"])
def test_package_paths_inside_and_plain_paths_still_load(tmp_path, uri):
    pkg = _package(tmp_path)
    p = _urdf(pkg / "urdf", _mesh_link(uri))
    assert mp.Robot.from_urdf(p).links[0].geometry


def test_an_empty_geometry_is_a_robot_error(tmp_path):
    """`<geometry/>` was an IndexError from the URDF parser."""
    p = _urdf(tmp_path, '<link name="base"><collision><geometry/></collision></link>')
    with pytest.raises(RobotError) as e:
        mp.Robot.from_urdf(p)
    assert e.value.field == "urdf link 'base'.collision.geometry" and "empty" in str(e.value)


@pytest.mark.parametrize(
    "origin, field",
    [
        ('<origin xyz="nan 0 0"/>', "urdf joint 'j'.origin.xyz"),
        ('<origin xyz="0 0 0" rpy="0 inf 0"/>', "urdf joint 'j'.origin.rpy"),
    ],
)
def test_non_finite_joint_origins_name_the_field(tmp_path, origin, field):
    """NaN in a joint origin was reported as 'the last row of a homogeneous pose'."""
    p = _urdf(tmp_path, f'<link name="base"/><link name="a"/><joint name="j" type="revolute"><parent link="base"/><child link="a"/>{origin}<limit lower="-1" upper="1"/></joint>')
    with pytest.raises(RobotError) as e:
        mp.Robot.from_urdf(p)
    assert e.value.field == field and "finite" in str(e.value) and "last row" not in str(e.value)


def test_non_finite_link_origins_name_the_field(tmp_path):
    p = _urdf(tmp_path, '<link name="base"><collision><origin xyz="0 nan 0"/><geometry><box size="1 1 1"/></geometry></collision></link>')
    with pytest.raises(RobotError) as e:
        mp.Robot.from_urdf(p)
    assert e.value.field == "urdf link 'base'.collision.origin.xyz" and e.value.value == "0 nan 0"


def test_non_finite_poses_are_not_a_bad_last_row():
    with pytest.raises(RobotError, match="finite") as e:
        mp.Robot("r", "fixed", [Link("a"), Link("b")], [Joint("j", 0, 1, "revolute", origin=np.full((4, 4), np.nan))]).core()
    assert "last row" not in str(e.value)


@pytest.mark.parametrize("parent, child, field", [(-1, 1, "parent"), (0, 2**64, "child"), (0, 2, "child"), (1.0, 1, "parent"), ("0", 1, "parent")])
def test_joint_link_indices_are_checked(parent, child, field):
    """Joint(parent=-1) was an OverflowError from the core."""
    with pytest.raises(RobotError) as e:
        mp.Robot("r", "fixed", [Link("a"), Link("b")], [Joint("j", parent, child, "revolute")])
    assert e.value.field == f"joint 'j'.{field}"


# ----------------------------------------------------------------------------- scene files: duplicate and unknown keys


def _scene_file(tmp_path, text):
    p = tmp_path / "s.json"
    p.write_text(text)
    return str(p)


def test_duplicate_json_keys_are_refused_with_where(tmp_path):
    text = json.dumps(_house_doc())
    first = text.index('"xyz"')
    dup = text[:first] + '"xyz": [1, 2, 0], ' + text[first:]
    with pytest.raises(SceneError) as e:
        mp.scenes.from_file(_scene_file(tmp_path, dup))
    assert e.value.field == "obstacles[0].xyz" and "duplicate key" in str(e.value)
    with pytest.raises(SceneError) as e:
        scenefile.load(_scene_file(tmp_path, '{"format": "morseplan.scene/1", "planar": false, "planar": true}'))
    assert e.value.field == "planar" and "duplicate" in str(e.value)
    with pytest.raises(SceneError) as e:
        mp.scenes.from_file(_scene_file(tmp_path, text.replace('"kind": "planar_box"', '"kind": "planar_box", "kind": "free_box"', 1)))
    assert e.value.field == "robot.kind"


@pytest.mark.parametrize(
    "edit, field",
    [
        (lambda d: d["obstacles"][15].update(rpy=d["obstacles"][15].pop("rpy_deg")), "obstacles[15].rpy"),
        (lambda d: d["obstacles"][0].update(radius=1), "obstacles[0].radius"),
        (lambda d: d.update(obstacle=[]), "obstacle"),
        (lambda d: d["bounds"].update(lowr=[0, 0, 0]), "bounds.lowr"),
        (lambda d: d["robot"].update(sise=[1, 1, 1]), "robot.sise"),
        (lambda d: d["query"].update(goals=[[1, 1, 0]]), "query.goals"),
        (lambda d: d["defaults"].update(sample=10), "defaults.sample"),
        (lambda d: d["moving_obstacles"].update(speed=2), "moving_obstacles.speed"),
        (lambda d: d["moving_obstacles"].update(bounds={"lower": [0, 0, 0], "upper": [1, 1, 1], "uper": 1}), "moving_obstacles.bounds.uper"),
    ],
)
def test_unknown_scene_file_keys_are_refused_listing_the_valid_ones(tmp_path, edit, field):
    """The typo "rpy" for "rpy_deg" was accepted silently (the obstacle left unrotated)."""
    d = _house_doc()
    d.setdefault("moving_obstacles", {"kind": "planar_box", "size": [6, 4, 2]})
    edit(d)
    with pytest.raises(SceneError) as e:
        mp.scenes.from_file(_scene_file(tmp_path, json.dumps(d)))
    assert e.value.field == field and "unknown key" in str(e.value) and "valid:" in str(e.value), str(e.value)


def test_the_built_in_scene_files_use_only_known_keys():
    for name in mp.scenes.names():
        mp.scenes.load(name)


# ----------------------------------------------------------------------------- PMPL queries


def test_a_query_line_with_a_missing_value_is_refused(tmp_path):
    """`0 5 5` for a 3-DOF robot was read as x=0, y=5, theta=5: the robot index as a
    coordinate."""
    q = tmp_path / "q.query"
    q.write_text("0 -8 -8 0.25\n# goal\n0 5 5\n")
    with pytest.raises(QueryError) as e:
        pmpl.read_query(str(q), 3)
    assert e.value.field == f"{q}:3" and "4 numbers" in str(e.value) and "has 3" in str(e.value)
    q.write_text("-8 -8 0.25\n5 5 0\n")
    with pytest.raises(QueryError, match="has 3"):
        pmpl.read_query(str(q), 3)
    q.write_text("0 -8 -8 0.25\n0 5 5 0\n")
    assert pmpl.read_query(str(q), 3) == [[-8, -8, 0.25], [5, 5, 0]]


# ----------------------------------------------------------------------------- configurations: real numbers only


BAD_CONFIGS = [
    ("abc", "numbers"),
    (b"abc", "numbers"),
    (["1", "2", "3"], "strings"),
    ([True, False, True], "booleans"),
    ([1, True, 0], "booleans"),
    (np.array([True, False, True]), "booleans"),
    ([1 + 0j, 0, 0], "complex"),
    (np.array([1, 2, 3], dtype=object), "objects"),
    (None, "numbers"),
]


def _entries(rm, house):
    """Every public entry that takes a configuration, as (name, call with q)."""
    robot = house.robot
    return [
        ("Roadmap.query start", lambda q: rm.query(q, house.goal)),
        ("Roadmap.query goal", lambda q: rm.query(house.start, q)),
        ("Roadmap.diverse_paths", lambda q: rm.diverse_paths(q, house.goal)),
        ("Roadmap.is_valid", lambda q: rm.is_valid(q)),
        ("Roadmap.motion_valid", lambda q: rm.motion_valid(house.start, q)),
        ("Roadmap.distance", lambda q: rm.distance(q, house.goal)),
        ("Roadmap.valid", lambda q: rm.valid([q] if not isinstance(q, np.ndarray) else q[None])),
        ("RecoveryPlanner start", lambda q: mp.RecoveryPlanner(rm, q, house.goal)),
        ("RecoveryPlanner goal", lambda q: mp.RecoveryPlanner(rm, house.start, q)),
        ("Robot.link_poses", lambda q: robot.link_poses(q)),
        ("MovingObstacles.random avoid", lambda q: mp.MovingObstacles.random(rm, 1, avoid=q)),
        ("MovingBody waypoints", lambda q: mp.MovingObstacles(house.scene, [mp.MovingBody("b", robot, [q, q], [0, 1])])),
    ]


@pytest.mark.parametrize("bad, kind", BAD_CONFIGS, ids=[repr(b[0])[:20] for b in BAD_CONFIGS])
def test_configurations_accept_real_numbers_only(small, house, bad, kind):
    """Strings, booleans and complex numbers were read as configurations ("1" as 1.0, True as
    1.0)."""
    for name, call in _entries(small, house):
        if bad is None and name in ("Roadmap.valid", "MovingObstacles.random avoid"):
            continue  # None: [None] is refused as objects; avoid=None means no avoid
        with pytest.raises((QueryError, ObstacleError)) as e:
            call(bad)
        assert kind in str(e.value), (name, str(e.value))


def test_real_configurations_of_any_numeric_type_are_accepted(small, house):
    for q in (house.start, list(house.start), np.asarray(house.start, dtype=np.float32), np.round(np.asarray(house.start)).astype(np.int64), tuple(float(x) for x in house.start)):
        small.is_valid(q)
        house.robot.link_poses(q)
        small.valid(np.atleast_2d(q))


# ----------------------------------------------------------------------------- roadmap parameters


def test_neighbours_beyond_the_samples_are_refused(house):
    """neighbours=2**64-1 gave a roadmap without edges (the radius of a neighbour that does
    not exist)."""
    for k in (2**64 - 1, 10**6, 200):
        with pytest.raises(ConfigError) as e:
            mp.Roadmap.build(house.scene, house.robot, samples=200, neighbours=k)
        assert e.value.field == "neighbours" and "samples - 1 = 199" in str(e.value)
    for k in (0, -1, 2**64, 2.5, True):
        with pytest.raises(ConfigError) as e:
            mp.Roadmap.build(house.scene, house.robot, samples=200, neighbours=k)
        assert e.value.field == "neighbours"
    assert mp.Roadmap.build(house.scene, house.robot, samples=200, neighbours=199).num_edges > 0


def test_planning_without_topology_is_a_clear_usage_error(house):
    """plan() on a roadmap built with topology=False blamed another parameter; it is a usage
    error, said before any work."""
    rm = mp.Roadmap.build(house.scene, house.robot, samples=300, topology=False)
    for call in (lambda: mp.RecoveryPlanner(rm, house.start, house.goal), lambda: rm.diverse_paths(house.start, house.goal), lambda: mp.plan(rm, house.start, house.goal, None, "replan")):
        with pytest.raises(ConfigError) as e:
            call()
        assert e.value.field == "topology" and "topology=False" in str(e.value) and "topology=True" in str(e.value)
    assert rm.query(house.start, house.goal) is not None  # static queries need no topology


# ----------------------------------------------------------------------------- moving bodies


def test_two_moving_bodies_of_one_name_are_refused(house):
    """Traces key motions by body name: the second body of a name replaced the first."""
    a = mp.MovingBody("cart", house.robot, [[-50, 30, 0], [-40, 30, 0]], [0, 10])
    b = mp.MovingBody("cart", house.robot, [[50, 30, 0], [40, 30, 0]], [0, 10])
    with pytest.raises(ObstacleError) as e:
        mp.MovingObstacles(house.scene, [a, b])
    assert e.value.field == "obstacle 'cart'.name" and e.value.value == "cart" and "two moving bodies" in str(e.value)
    with pytest.raises(ObstacleError):
        mp.MovingObstacles(house.scene, [mp.MovingBody(7, house.robot, [[-50, 30, 0]], [0])])  # type: ignore[arg-type]


def test_random_bodies_have_unique_names(small):
    obs = mp.MovingObstacles.random(small, 5, seed=1)
    names = [b.name for b in obs.bodies]
    assert len(set(names)) == len(names)


# ----------------------------------------------------------------------------- loaders: file errors are typed


def test_directories_given_as_files_are_typed_errors(tmp_path, house):
    d = tmp_path / "a_folder.json"
    d.mkdir()
    with pytest.raises(RoadmapFileError) as e:
        mp.Roadmap.load(str(d), house.scene, house.robot)
    assert str(d) in str(e.value)
    cases = [
        (SceneError, lambda: scenefile.load(str(d))),
        (RobotError, lambda: mp.Robot.from_urdf(d)),
        (RobotError, lambda: mp.Robot.from_pmpl(d)),
        (SceneError, lambda: mp.Scene.from_pmpl(d)),
        (SceneError, lambda: pmpl.read_mesh(str(d))),
        (QueryError, lambda: pmpl.read_query(str(d), 3)),
        (QueryError, lambda: pmpl.read_xml_query(str(d), 3)),
    ]
    for cls, call in cases:
        with pytest.raises(cls) as e:
            call()
        assert "directory" in str(e.value) and str(d) in str(e.value), str(e.value)
    urdf = _urdf(tmp_path, '<link name="base"/>')
    with pytest.raises(RobotError, match="directory") as e:
        mp.Robot.from_urdf(urdf, srdf=d)
    assert e.value.field == "srdf"
    with pytest.raises(RobotError, match="directory"):
        mp.Robot.from_urdf(_urdf(tmp_path, _mesh_link(str(d)), name="m.urdf"))


def test_unreadable_files_are_typed_errors(tmp_path, monkeypatch):
    """A file that exists but cannot be read (permissions; simulated: tests may run as root)."""
    urdf = _urdf(tmp_path, '<link name="base"/>')
    srdf = tmp_path / "r.srdf"
    srdf.write_text('<robot name="r"/>')
    scene = tmp_path / "s.json"
    scene.write_text(json.dumps(_house_doc()))
    query = tmp_path / "q.xml"
    query.write_text("<x/>")
    real_open = builtins.open
    denied = {str(urdf), str(srdf), str(scene), str(query)}

    def fake_open(file, *a, **k):
        if os.fspath(file) in denied:
            raise PermissionError(errno.EACCES, "Permission denied", os.fspath(file))
        return real_open(file, *a, **k)

    monkeypatch.setattr(builtins, "open", fake_open)
    for cls, call, path in (
        (RobotError, lambda: mp.Robot.from_urdf(urdf), urdf),
        (SceneError, lambda: scenefile.load(str(scene)), scene),
        (QueryError, lambda: pmpl.read_xml_query(str(query), 3), query),
    ):
        with pytest.raises(cls, match="could not be read") as e:
            call()
        assert str(path) in str(e.value)
    denied.discard(str(urdf))
    with pytest.raises(RobotError, match="could not be read") as e:
        mp.Robot.from_urdf(urdf, srdf=srdf)
    assert e.value.field == "srdf"


# ----------------------------------------------------------------------------- pictures and animations


def test_plot_on_a_3d_scene_is_refused_before_the_work(tmp_path, capsys, monkeypatch):
    """`--plot` on Pipes drew a grey square, after the whole run."""
    monkeypatch.chdir(tmp_path)

    def no_build(*a, **k):
        raise AssertionError("the roadmap was built before --plot was checked")

    monkeypatch.setattr(cli, "build_roadmap", no_build)
    code, _, err = _cli(["run", "pipes", "--plot", "p.png"], capsys)
    assert code == cli.EXIT_INPUT and "--plot" in err and "not a 2D scene" in err, err
    code, _, err = _cli(["run", "house", "--plot", "p.txt"], capsys)
    assert code == cli.EXIT_INPUT and "--plot = 'p.txt'" in err and "unknown picture format" in err, err
    assert not list(tmp_path.iterdir())


def test_a_3d_result_figure_is_refused():
    from morseplan import plot

    fake = type("R", (), {"scene": mp.scenes.load("pipes").scene})()
    with pytest.raises(ConfigError, match="not a 2D scene"):
        plot.result_figure(fake)


@pytest.fixture(scope="module")
def failed_execution(house):
    rm = mp.Roadmap.build(house.scene, house.robot, samples=1500, seed=3)
    planner = mp.RecoveryPlanner(rm, house.start, house.goal)
    obstacles = mp.MovingObstacles.random(rm, 10, seed=1, avoid=house.start)
    run = mp.Execution(planner, obstacles, deviation=1.0, seed=1, strategy="none").run()
    if run.success:
        pytest.skip("this seed's execution succeeded on this build: no failed execution to animate")
    return run


def test_a_failed_execution_animates_what_was_executed(failed_execution, tmp_path):
    """A failed execution had a trace of what the robot did but could not be animated."""
    r = failed_execution
    assert not r.success and r.has_motion
    info = r.animate(str(tmp_path / "run.gif"), frames=3)
    assert info.frames == 3 and os.path.getsize(tmp_path / "run.gif") > 0
    assert abs(info.duration_s - (r.path.times[-1] - r.path.times[0])) < 1e-6


def test_pose_is_documented():
    assert "rpy" in (mp.pose.__doc__ or "") and "mp.pose" in open(os.path.join(HERE, "..", "README.md")).read()


# ----------------------------------------------------------------------------- the test suite's skip reasons


def test_every_skip_says_why():
    """pytest prints skip reasons with -rs; every skip in tests/ gives one."""
    import ast

    with open(os.path.join(HERE, "..", "pyproject.toml")) as fh:
        addopts = re.search(r'^addopts\s*=\s*"([^"]*)"', fh.read(), re.M)
    assert addopts is not None and "-rs" in addopts.group(1).split()
    for name in sorted(os.listdir(HERE)):
        if not name.endswith(".py"):
            continue
        with open(os.path.join(HERE, name)) as fh:
            tree = ast.parse(fh.read())
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)):
                continue
            kw = {k.arg for k in node.keywords}
            attr = node.func.attr
            if attr == "skip" and isinstance(node.func.value, ast.Name):  # pytest.skip(reason)
                assert node.args or "reason" in kw, (name, node.lineno)
            elif attr == "importorskip" or attr == "skipif" or (attr == "skip" and isinstance(node.func.value, ast.Attribute)):
                assert "reason" in kw or (attr == "skip" and node.args), (name, node.lineno, attr)


# ----------------------------------------------------------------------------- URDF structure: cycles, two parents, huge chains


def _joint(name, parent, child):
    return f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/><limit lower="-1" upper="1"/></joint>'


def _links(*names):
    return "".join(f'<link name="{n}"/>' for n in names)


def _load_within(seconds, call):
    """Run `call` under an alarm: a Python loop that never ends fails the test instead of
    hanging the suite."""
    import signal

    def timeout(*_):
        raise AssertionError(f"did not return within {seconds} s")

    old = signal.signal(signal.SIGALRM, timeout)
    signal.alarm(seconds)
    try:
        return call()
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


@pytest.mark.parametrize(
    "body, field, names",
    [
        # a joint whose parent is its own child
        (_links("base", "a") + _joint("j0", "base", "a") + _joint("loop", "a", "a"), "urdf joint 'loop'", ["loop"]),
        # a cycle below the root: base -> a -> b -> c -> a (a then has two parents)
        (_links("base", "a", "b", "c") + _joint("j0", "base", "a") + _joint("j1", "a", "b") + _joint("j2", "b", "c") + _joint("back", "c", "a"), "urdf joint 'back'.child", ["back", "j0"]),
        # a cycle apart from the root: a -> b -> c -> a, each link one parent
        (_links("base", "a", "b", "c") + _joint("j1", "a", "b") + _joint("j2", "b", "c") + _joint("j3", "c", "a"), "urdf joints", ["j1", "j2", "j3"]),
        # a link with two parent joints (no cycle)
        (_links("base", "a", "b") + _joint("j0", "base", "a") + _joint("j1", "base", "b") + _joint("j2", "a", "b"), "urdf joint 'j2'.child", ["j2", "j1"]),
    ],
)
def test_urdf_joints_that_are_not_a_tree_are_robot_errors(tmp_path, body, field, names):
    """A joint whose parent is its own child, or any cycle below the root, looped forever in
    the breadth-first order of Robot.from_urdf; now a RobotError naming the joints."""
    p = _urdf(tmp_path, body)
    with pytest.raises(RobotError) as e:
        _load_within(20, lambda: mp.Robot.from_urdf(p))
    assert e.value.field == field, str(e.value)
    for n in names:
        assert f"'{n}'" in str(e.value), str(e.value)
    assert "tree" in str(e.value)


def test_a_urdf_tree_still_loads_in_any_joint_order(tmp_path):
    p = _urdf(tmp_path, _links("c", "b", "base", "a") + _joint("j2", "b", "c") + _joint("j0", "base", "a") + _joint("j1", "a", "b"))
    r = mp.Robot.from_urdf(p)
    assert [link.name for link in r.links] == ["base", "a", "b", "c"] and r.dof == 3


def _chain_urdf(tmp_path, n):
    body = _links(*[f"l{i}" for i in range(n)]) + "".join(_joint(f"j{i}", f"l{i}", f"l{i + 1}") for i in range(n - 1))
    return _urdf(tmp_path, body, name=f"chain{n}.urdf")


def test_a_huge_chain_is_refused_at_the_stated_link_limit(tmp_path):
    """A 1,000-link chain made Robot.core() take minutes and gigabytes (the core's
    self-collision bounds cost about links^3.4): a RobotError stating the limit, at once."""
    from morseplan._validate import INPUT_LIMITS

    limit = INPUT_LIMITS["max_links"]
    p = _chain_urdf(tmp_path, 1000)
    with pytest.raises(RobotError) as e:
        _load_within(20, lambda: mp.Robot.from_urdf(p))
    assert e.value.field == "urdf" and "1,000 links" in str(e.value) and f"limit of {limit}" in str(e.value)
    with pytest.raises(RobotError) as e:
        mp.Robot("r", "fixed", [Link(f"l{i}") for i in range(limit + 1)])
    assert e.value.field == "links" and e.value.value == limit + 1
    with pytest.raises(RobotError):
        mp.Robot.free_chain(limit + 1)
    assert "512 links" in open(os.path.join(HERE, "..", "README.md")).read()


def test_a_chain_within_the_limit_loads(tmp_path):
    r = mp.Robot.from_urdf(_chain_urdf(tmp_path, 60))
    assert len(r.links) == 60 and r.dof == 59
    r.core()


# ----------------------------------------------------------------------------- loops over user counts, checked before they start


@pytest.fixture(scope="module")
def small_problem(small, house):
    planner = mp.RecoveryPlanner(small, house.start, house.goal)
    obstacles = mp.MovingObstacles.random(small, 3, seed=1, avoid=house.start)
    return planner, obstacles


def test_a_tiny_control_period_is_refused_before_the_run(small_problem):
    """Execution(control_period=1e-9) ran 6e11 control steps with no step limit."""
    planner, obstacles = small_problem
    for kw in ({"control_period": 1e-9}, {"control_period": 1e-3, "max_time": 1e5}):
        with pytest.raises(ConfigError) as e:
            _load_within(20, lambda kw=kw: mp.Execution(planner, obstacles, **kw))
        assert e.value.field == "control_period" and "control steps" in str(e.value) and "10,000,000" in str(e.value), str(e.value)
    mp.Execution(planner, obstacles, control_period=1e-4, max_time=1000)  # 10**7 steps: allowed


def test_a_tiny_control_period_on_the_command_line_is_refused_before_the_build(capsys, monkeypatch):
    def no_build(*a, **k):
        raise AssertionError("the roadmap was built before --control-period was checked")

    monkeypatch.setattr(cli, "build_roadmap", no_build)
    code, _, err = _cli(["run", "house", "--control-period", "1e-9", "--obstacles", "2"], capsys)
    assert code == cli.EXIT_INPUT and "--control-period" in err and "control steps" in err, err


def test_a_long_max_time_is_checked_against_the_memory_limit(small_problem):
    """Execution(max_time=1e7): the true bodies' trajectories over max_time were generated
    whatever their size; now their memory is estimated first."""
    planner, obstacles = small_problem
    with pytest.raises(ConfigError) as e:
        _load_within(20, lambda: mp.Execution(planner, obstacles, max_time=1e7, control_period=10.0, max_memory_bytes=10**8))
    assert e.value.field == "max_time" and "max_memory_bytes = 100,000,000" in str(e.value), str(e.value)
    with pytest.raises(ConfigError) as e:
        _load_within(20, lambda: mp.Execution(planner, obstacles, max_time=1e10, control_period=1e4))
    assert e.value.field == "max_time" and "max_memory_bytes = 4,294,967,296" in str(e.value)


def test_a_huge_deviation_is_blamed_for_the_memory_it_needs(small_problem):
    """Execution(deviation=1e300) was refused naming max_time, which the user had left at its
    default: a body deviating by D runs up to 1 + D times its speed, so the deviation is named
    when the given trajectories would fit (whatever the deviation, 3 or 1e300)."""
    from morseplan.execution import truth_bytes

    planner, obstacles = small_problem
    with pytest.raises(ConfigError) as e:
        mp.Execution(planner, obstacles, deviation=1e300)
    assert e.value.field == "deviation" and e.value.value == 1e300 and "max_memory_bytes" in str(e.value), str(e.value)
    # A limit between the given trajectories' size and a deviation of 1's.
    at0, at1 = truth_bytes(obstacles.bodies, 0.0, 600.0), truth_bytes(obstacles.bodies, 1.0, 600.0)
    assert at0 < at1
    for d in (3.0, 1e300):
        with pytest.raises(ConfigError) as e:
            mp.Execution(planner, obstacles, deviation=d, max_memory_bytes=(at0 + at1) // 2)
        assert e.value.field == "deviation" and e.value.value == d, str(e.value)
    with pytest.raises(ConfigError) as e:
        mp.Execution(planner, obstacles, deviation=0.3, max_time=1e10, control_period=1e4)
    assert e.value.field == "max_time"


def test_the_truth_estimate_bounds_the_real_trajectories(small_problem):
    from morseplan.execution import truth_bytes

    planner, obstacles = small_problem
    for d, t in ((0.0, 300.0), (0.5, 3000.0)):
        truth = mp.Execution(planner, obstacles, deviation=d, max_time=t, seed=2).truth
        real = sum(len(b.times) * (np.atleast_2d(b.waypoints).shape[1] + 1) * 8 for b in truth.bodies)
        assert real <= truth_bytes(obstacles.bodies, d, t) <= 20 * real + 10_000


def test_moving_obstacle_counts_have_a_stated_limit(small, capsys, monkeypatch, tmp_path):
    """--obstacles 1000000 on a scene file allowing it drew a million walks (minutes, GBs)."""
    from morseplan._validate import INPUT_LIMITS

    limit = INPUT_LIMITS["max_moving_obstacles"]
    with pytest.raises(ConfigError) as e:
        mp.MovingObstacles.random(small, 10**6)
    assert e.value.field == "obstacles" and f"limit of {limit:,}" in str(e.value)
    doc = _house_doc()
    doc["defaults"] = dict(doc.get("defaults", {}), obstacle_range=[2, 10**6])
    path = tmp_path / "big.json"
    path.write_text(json.dumps(doc))

    def no_build(*a, **k):
        raise AssertionError("the roadmap was built before --obstacles was checked")

    monkeypatch.setattr(cli, "build_roadmap", no_build)
    code, _, err = _cli(["run", str(path), "--obstacles", "1000000"], capsys)
    assert code == cli.EXIT_INPUT and "--obstacles" in err and f"{limit:,}" in err, err


def test_link_poses_at_many_times_is_checked_against_the_memory_limit(small_problem):
    """link_poses_at with 10**7 times built nested lists of 10**7 x bodies x links x 7 floats
    (an abort for lack of memory); now a ConfigError naming times, before the core call."""
    _, obstacles = small_problem
    times = np.linspace(0, 100, 10**7)
    with pytest.raises(ConfigError) as e:
        _load_within(20, lambda: obstacles.link_poses_at(times))
    assert e.value.field == "times" and "max_memory_bytes" in str(e.value)
    with pytest.raises(ConfigError):
        obstacles.link_poses_at(np.zeros(1000), max_memory_bytes=1000)
    assert obstacles.link_poses_at([0.0, 1.5]).shape == (2, 3, 1, 7)
    with pytest.raises(QueryError):
        obstacles.link_poses_at([0.0, float("nan")])


# ----------------------------------------------------------------------------- reads bounded: special files and sizes


def _fifo(tmp_path, name="pipe"):
    if not hasattr(os, "mkfifo"):
        pytest.skip("os.mkfifo is not available on this system")
    p = tmp_path / name
    os.mkfifo(p)
    return p


def _loaders(house, p):
    """Every loader of a user file, as (error class, call on path p)."""
    from morseplan import viewer

    s = str(p)
    return [
        (RoadmapFileError, lambda: mp.Roadmap.load(s, house.scene, house.robot)),
        (SceneError, lambda: scenefile.load(s)),
        (SceneError, lambda: mp.scenes.from_file(s)),
        (RobotError, lambda: mp.Robot.from_urdf(s)),
        (RobotError, lambda: mp.Robot.from_pmpl(s)),
        (SceneError, lambda: mp.Scene.from_pmpl(s)),
        (SceneError, lambda: pmpl.read_mesh(s)),
        (SceneError, lambda: pmpl.read_byu(s)),
        (SceneError, lambda: pmpl.read_obj(s)),
        (QueryError, lambda: pmpl.read_query(s, 3)),
        (QueryError, lambda: pmpl.read_xml_query(s, 3)),
        (ConfigError, lambda: viewer._read_json(s)),
    ]


def test_a_fifo_is_refused_by_every_loader_without_blocking(tmp_path, house):
    """Roadmap.load on a FIFO blocked forever (deaf to Ctrl-C): every loader now refuses
    anything but a regular file from os.stat, before opening it."""
    p = _fifo(tmp_path)
    for cls, call in _loaders(house, p):
        with pytest.raises(cls) as e:
            _load_within(10, call)
        assert "FIFO" in str(e.value) and str(p) in str(e.value), str(e.value)
    urdf = _urdf(tmp_path, '<link name="base"/>')
    with pytest.raises(RobotError, match="FIFO") as e:
        _load_within(10, lambda: mp.Robot.from_urdf(urdf, srdf=p))
    assert e.value.field == "srdf"
    mesh = _urdf(tmp_path, _mesh_link(str(p)), name="m.urdf")
    with pytest.raises(RobotError, match="FIFO"):
        _load_within(10, lambda: mp.Robot.from_urdf(mesh))


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="/dev/zero does not exist on this system")
def test_dev_zero_and_links_to_it_are_refused(tmp_path, house):
    """Roadmap.load('/dev/zero') read 7 GB in 12 s."""
    link = tmp_path / "zero.mpmap"
    link.symlink_to("/dev/zero")
    for p in ("/dev/zero", link):
        for cls, call in _loaders(house, p):
            with pytest.raises(cls) as e:
                _load_within(10, call)
            assert "character device" in str(e.value) and str(p) in str(e.value), str(e.value)
    code = cli.main(["run", "house", "--roadmap", "/dev/zero"])
    assert code == cli.EXIT_INPUT


def test_the_cli_refuses_a_fifo_roadmap_with_one_line(tmp_path, capsys):
    p = _fifo(tmp_path)
    code, _, err = _load_within(20, lambda: _cli(["run", "house", "--roadmap", str(p)], capsys))
    assert code == cli.EXIT_INPUT and err.count("\n") == 1 and "FIFO" in err, err


def test_files_above_the_size_limit_are_refused_before_reading(tmp_path, house, monkeypatch):
    from morseplan import _validate

    big = tmp_path / "big.json"
    with open(big, "wb") as fh:  # sparse: no disk used
        fh.truncate(_validate.INPUT_LIMITS["max_input_file_bytes"] + 1)
    for cls, call in _loaders(house, big)[1:]:
        with pytest.raises(cls) as e:
            call()
        assert "above the input file limit" in str(e.value) and str(big) in str(e.value), str(e.value)
    huge = tmp_path / "huge.mpmap"
    with open(huge, "wb") as fh:
        fh.truncate(mp._core.LIMIT_DEFAULTS["max_memory_bytes"] + 1)
    with pytest.raises(RoadmapFileError, match="above the input file limit"):
        mp.Roadmap.load(str(huge), house.scene, house.robot)
    assert "max_input_file_bytes" in open(os.path.join(HERE, "..", "README.md")).read()


# -- A roadmap file that was modified and re-checksummed ------------------------------------------

_M = 2**64 - 1
_P1, _P2, _P3, _P4, _P5 = 0x9E3779B185EBCA87, 0xC2B2AE3D27D4EB4F, 0x165667B19E3779F9, 0x85EBCA77C2B2AE63, 0x27D4EB2F165667C5


def _rotl(x, r):
    return ((x << r) | (x >> (64 - r))) & _M


def _xxh64(data: bytes) -> int:
    """XXH64 with seed 0 (docs/formats.md), written from the specification: the test forges
    files the way an attacker would, without morseplan's code."""
    import struct

    def rnd(acc, lane):
        return (_rotl((acc + lane * _P2) & _M, 31) * _P1) & _M

    n, i = len(data), 0
    if n >= 32:
        v = [(_P1 + _P2) & _M, _P2, 0, (-_P1) & _M]
        while i + 32 <= n:
            for k in range(4):
                v[k] = rnd(v[k], struct.unpack_from("<Q", data, i + 8 * k)[0])
            i += 32
        h = (_rotl(v[0], 1) + _rotl(v[1], 7) + _rotl(v[2], 12) + _rotl(v[3], 18)) & _M
        for k in range(4):
            h = ((h ^ rnd(0, v[k])) * _P1 + _P4) & _M
    else:
        h = _P5
    h = (h + n) & _M
    while i + 8 <= n:
        h = (_rotl(h ^ rnd(0, struct.unpack_from("<Q", data, i)[0]), 27) * _P1 + _P4) & _M
        i += 8
    if i + 4 <= n:
        h = (_rotl(h ^ (struct.unpack_from("<I", data, i)[0] * _P1) & _M, 23) * _P2 + _P3) & _M
        i += 4
    while i < n:
        h = (_rotl(h ^ (data[i] * _P5) & _M, 11) * _P1) & _M
        i += 1
    h ^= h >> 33
    h = (h * _P2) & _M
    h ^= h >> 29
    h = (h * _P3) & _M
    return h ^ (h >> 32)


def test_a_forged_edge_through_a_wall_is_never_returned(tmp_path):
    """A roadmap file whose first edge is replaced by one through a wall (its true length, the
    checksums recomputed) loads, but no path through that edge is returned: the loaded roadmap
    validates the motions of the edges it hands out (RoadmapFileError)."""
    import struct

    house = mp.scenes.load("house")
    rm = mp.Roadmap.build(house.scene, house.robot, samples=300, seed=1, topology=False)
    assert _xxh64(b"") == 0xEF46DB3751D8E999
    verts = rm.vertices()
    # Two vertices far apart whose straight motion collides: the forged edge is a shortcut.
    pick = np.random.default_rng(0).choice(len(verts), 40, replace=False)
    pairs = sorted(((rm.distance(verts[a], verts[b]), int(min(a, b)), int(max(a, b))) for k, a in enumerate(pick) for b in pick[k + 1 :]), reverse=True)
    comp = rm.components()  # within one component, so the stored components stay right
    _, u, v = next(p for p in pairs if comp[p[1]] == comp[p[2]] and not rm.motion_valid(verts[p[1]], verts[p[2]]))
    path = tmp_path / "house.mpmap"
    rm.save(path)
    data = bytearray(path.read_bytes())
    body = data[48:]
    assert struct.unpack_from("<Q", data, 24)[0] == _xxh64(bytes(body)), "the test's XXH64 is the file's"
    i = 0
    while i < len(body):
        tag, length = bytes(body[i : i + 4]), struct.unpack_from("<Q", body, i + 4)[0]
        if tag == b"EDGE":
            p = i + 12
            m = struct.unpack_from("<Q", body, p)[0]
            struct.pack_into("<II", body, p + 8, u, v)
            struct.pack_into("<d", body, p + 8 + 8 * m, float(rm.distance(verts[u], verts[v])))
        i += 12 + length
    data[48:] = body
    struct.pack_into("<Q", data, 24, _xxh64(bytes(body)))
    struct.pack_into("<Q", data, 40, _xxh64(bytes(data[:40])))
    path.write_bytes(bytes(data))
    forged = mp.Roadmap.load(path, house.scene, house.robot)
    with pytest.raises(RoadmapFileError, match="not valid in this scene"):
        forged.query(verts[u], verts[v])
    # The untouched file's roadmap returns the same query's path, its edges all valid.
    rm.save(tmp_path / "plain.mpmap")
    plain = mp.Roadmap.load(tmp_path / "plain.mpmap", house.scene, house.robot).query(verts[u], verts[v])
    assert plain.success and all(rm.motion_valid(a, b) for a, b in zip(plain.configs[:-1], plain.configs[1:]))
