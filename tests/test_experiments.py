"""The built-in scenes and the paper's experiments script: the quick grid end to end, the Dask
path on a LocalCluster, and the script's bad input."""

from __future__ import annotations

import csv

import pytest

import morseplan as mp
from morseplan import ConfigError, cli, experiments


def test_builtin_scenes_are_listed(capsys):
    assert set(mp.scenes.names()) == {"office", "house", "pipes", "pipes-hetero", "tabletop", "arm"}
    assert cli.main(["scenes"]) == 0
    out = capsys.readouterr().out
    for name, dof in (("office", 3), ("house", 3), ("pipes", 9), ("pipes-hetero", 9), ("tabletop", 14), ("arm", 7)):
        assert name in out and f"{dof:>2} DOF" in out


@pytest.mark.parametrize("name", ["office", "house", "pipes", "pipes-hetero", "tabletop", "arm"])
def test_default_queries_are_valid_and_their_straight_line_is_blocked(name):
    b = mp.scenes.load(name)
    rm = mp.Roadmap.build(b.scene, b.robot, samples=30, seed=0, topology=False)
    assert rm.is_valid(b.start) and rm.is_valid(b.goal)
    assert not rm.motion_valid(b.start, b.goal), "the default query must not be a straight line"
    lo, hi = b.obstacle_range
    assert 0 < lo < hi
    body = b.obstacle_robot or b.robot
    if name == "pipes-hetero":
        assert body.dof == 6
    if name == "tabletop":
        assert body.dof == 6 and b.obstacle_bounds is not None


def test_tabletop_robot_is_a_14_dof_dual_arm():
    b = mp.scenes.load("tabletop")
    assert b.robot.dof == 14 and b.robot.base == "fixed"
    names = [l.name for l in b.robot.links]
    assert "l_gripper_link" in names and "r_gripper_link" in names


def test_quick_benchmark_writes_csv_figures_and_table(tmp_path):
    out = tmp_path / "bench"
    assert experiments.main(["--quick", "--out", str(out), "--workers", "2"]) == 0
    for f in ("results.csv", "fig5.png", "fig6.png", "fig7.png", "table1.md", "summary.md", "waiting.md"):
        assert (out / f).stat().st_size > 0, f
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert {r["scene"] for r in rows} == {"house", "office"}
    assert {r["planner"] for r in rows} == {"t2", "t1", "replan", "t2-wait", "replan-wait"}
    assert len(rows) == 2 * 2 * 2 * 5  # scenes x seeds x counts x planners
    for r in rows:  # the paper's planners never wait
        if r["planner"] in ("t2", "t1", "replan"):
            assert float(r["wait_time_s"]) == 0.0
    assert sum(int(r["success"]) for r in rows) >= 0.8 * len(rows)
    table = (out / "table1.md").read_text()
    assert "| house | 10 |" in table and "5033 / 5033" in table  # ours beside the paper's


def test_dask_sweep_on_a_local_cluster_gives_the_same_rows():
    from distributed import Client, LocalCluster

    jobs = [("house", 1, [2, 6], ["t2", "t1"], experiments.DEFAULT_PAPER_ENVS, 1500)]
    local = experiments.run_sweep(jobs, workers=1, progress=False)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, Client(cluster) as client:
        remote = experiments.run_sweep(jobs, scheduler=client, progress=False)
    strip = lambda rows: [{k: v for k, v in r.items() if not k.endswith("_time_s")} for r in rows]
    assert strip(local) == strip(remote)
    assert len(local) == 4


def test_benchmark_bad_input(tmp_path):
    with pytest.raises(ConfigError, match="unknown scene"):
        experiments.main(["--scenes", "castle", "--out", str(tmp_path)])
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(ConfigError, match="cannot write"):
        experiments.main(["--quick", "--out", str(blocker / "sub")])
    with pytest.raises(ConfigError, match="did not answer"):
        experiments.main(["--quick", "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9", "--timeout", "2"])


def test_run_refuses_more_obstacles_than_a_scene_holds(capsys):
    assert cli.main(["run", "house", "--obstacles", "1000"]) == 2
    assert "at most" in capsys.readouterr().err


def test_cli_bench_hands_every_option_to_the_benchmark(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["bench", "--help"])
    assert e.value.code == 0
    assert "--quick" in capsys.readouterr().out
    assert cli.main(["bench", "--quick", "--scenes", "castle"]) == 2
    assert "unknown scene" in capsys.readouterr().err
