"""Sweeps and calibration on Dask (cosserat_fem/study): the same metrics bit for bit as runs made
one by one, a worker killed mid-sweep, a second invocation that computes nothing, a failing
point that does not stop the others, bad input refused by name, and a calibration that recovers
a known parameter. One LocalCluster of 2 workers serves the module."""

import io
import json
import os
import signal
import time

import distributed  # noqa: E402, F401  (the test extra installs both: missing, they fail, not skip)
import pandas  # noqa: E402, F401
import pytest

from cosserat_fem.cli import main  # noqa: E402
from cosserat_fem.errors import StudyError  # noqa: E402
from cosserat_fem.run import run_scenario  # noqa: E402
from cosserat_fem.scenarios import load_scenario  # noqa: E402
from cosserat_fem.study import calibrate, load_table, plot_sweep, sweep  # noqa: E402
from cosserat_fem.study.spec import apply, parse_values  # noqa: E402

STRIP = """
[scenario]
name = "strip"
[mesh]
size = [2.0, 1.0]
nodes = [5, 3]
[material]
eta = 10.0
xi = 0.1
[body]
mass = 1.0
damping = 1.0
[[constraints]]
type = "clamp"
where = { edge = "a1_min" }
[[loads]]
type = "gravity"
g = [0.0, 0.0, -1.0]
[time]
t_end = 0.3
dt = 0.1
"""

GRID = {"mesh.nodes": ["5x3", "7x3"], "material.xi": [0.05, 0.1, 0.2]}


@pytest.fixture(scope="module")
def strip(tmp_path_factory):
    path = tmp_path_factory.mktemp("scenario") / "strip.toml"
    path.write_text(STRIP)
    return str(path)


@pytest.fixture(scope="module")
def client():
    from distributed import Client

    from cosserat_fem.study.cluster import local_cluster

    cluster, _ = local_cluster(workers=2, threads=1)
    with Client(cluster) as c:
        c.wait_for_workers(2)
        yield c
    cluster.close()


@pytest.fixture(scope="module")
def grid(strip, client, tmp_path_factory):
    """The 2 x 3 grid sweep, run once for the tests that read it."""
    out = tmp_path_factory.mktemp("grid") / "sweep"
    log = io.StringIO()
    rows = {}
    result = sweep(strip, GRID, out=out, scheduler=client, stream=log, interval=3600, on_point=rows.__setitem__)
    # what came back from the workers is plain data: numbers and strings
    assert all(type(v) in (str, float) for row in rows.values() for v in row.values())
    return result, out, log.getvalue()


def _summary(folder):
    return json.loads((folder / "summary.json").read_text())


def _stamps(folder):
    return {p: p.stat().st_mtime_ns for p in sorted(folder.rglob("*")) if p.is_file()}


def test_grid_sweep_matches_the_runs_made_one_by_one(grid, strip, client, tmp_path):
    result, out, log = grid
    assert sorted(result.computed) == list(range(6)) and result.failed == []
    # one run per worker process, on one core each (2 workers on this 2-core cluster)
    # (and without Dask's MALLOC_TRIM_THRESHOLD_, which costs the runs a third more CPU time)
    names = ("COSSERAT_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS", "MALLOC_TRIM_THRESHOLD_")
    envs = client.run(lambda: tuple(os.environ.get(k) for k in names))
    assert set(envs.values()) == {("1", "1", "1", None)}
    from threadpoolctl import ThreadpoolController

    from cosserat_fem.study.worker import _thread_limits

    base = load_scenario(strip)
    table = load_table(out)
    assert list(table["point"]) == list(range(6))
    for i, (nodes, xi) in enumerate([(n, x) for n in ([5, 3], [7, 3]) for x in (0.05, 0.1, 0.2)]):
        raw = apply(apply(base.raw, "mesh.nodes", nodes), "material.xi", xi)
        from cosserat_fem.scenarios import Scenario

        with _thread_limits(1):  # MKL's results are bit-identical for one thread count (linalg.py)
            ref = run_scenario(Scenario.from_dict(raw), tmp_path / f"ref{i}", render=False, progress=False)
        point = _summary(out / "points" / f"{i:04d}")
        assert point["nodes"] == nodes and point["status"] == "finished"
        assert point["metrics"] == ref["metrics"]  # every float, bit for bit
        assert point["energies"] == ref["energies"]
        row = table.iloc[i]
        assert (row["mesh.nodes"], row["material.xi"]) == (f"{nodes[0]}x{nodes[1]}", xi)
        assert row["lowest_point"] == ref["metrics"]["lowest_point"]
        assert row["elastic_energy"] == ref["metrics"]["elastic_energy"]
        assert row["kinetic_energy"] == ref["energies"]["kinetic"]
    assert ThreadpoolController().select(internal_api="mkl").info()[0]["num_threads"] >= 1
    # the CSV holds the same table; the log has one line per point and the overall progress
    csv = (out / "results.csv").read_text().splitlines()
    assert len(csv) == 7 and csv[0].startswith("point,mesh.nodes,material.xi,status")
    assert sorted(line.split(" (")[0] for line in log.splitlines() if line.startswith("point ")) == [
        f"point {i}" for i in range(6)
    ]
    assert "sweep: 6/6 done, 0 running, 0 failed" in log
    assert f"Dask dashboard: http://127.0.0.1:{client.scheduler_info()['services']['dashboard']}/status" in log


def test_second_invocation_computes_nothing(grid, strip):
    result, out, _ = grid
    before = _stamps(out / "points")
    start = time.perf_counter()
    # an unreachable scheduler proves that no cluster is even contacted
    again = sweep(strip, GRID, out=out, scheduler="tcp://127.0.0.1:9", timeout=0.5, progress=False)
    assert time.perf_counter() - start < 5
    assert again.computed == [] and again.reused == list(range(6))
    assert _stamps(out / "points") == before
    assert again.table.drop(columns=[]).equals(result.table)


def test_a_worker_killed_mid_sweep(strip, client, tmp_path):
    """Kill the worker process running a point that has written a checkpoint: the point is run
    again from that checkpoint, the others are not recomputed, every point is there once."""
    out = tmp_path / "sweep"
    seen = {}

    def on_point(index, row):
        if seen:
            return
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not seen:
            for address, keys in client.processing().items():
                for key in keys:
                    i = int(key.split("-")[2])
                    folder = out / "points" / f"{i:04d}"
                    saved = _summary(folder) if (folder / "summary.json").exists() else {}
                    if saved.get("status") == "running" and saved.get("t", 0) > 0:  # a checkpoint past t = 0
                        seen["finished"] = {
                            j: _stamps(out / "points" / f"{j:04d}")
                            for j in range(2)
                            if (out / "points" / f"{j:04d}" / "summary.json").exists()
                            and _summary(out / "points" / f"{j:04d}")["status"] == "finished"
                        }
                        pid = client.run(os.getpid, workers=[address])[address]
                        os.kill(pid, signal.SIGKILL)
                        seen["killed"] = i
                        break
                if seen:
                    break
            time.sleep(0.05)

    result = sweep(
        strip,
        {"material.xi": [0.05, 0.1], "time.t_end": [0.3, 1.2]},  # the second runs on when the first ends
        mode="zip",
        out=out,
        scheduler=client,
        checkpoint_every=2,
        progress=False,
        on_point=on_point,
    )
    assert "killed" in seen, "no point was running with a checkpoint when the first finished"
    table = result.table
    assert sorted(table["point"]) == [0, 1] and list(table["status"]) == ["finished"] * 2
    assert sorted(p.name for p in (out / "points").iterdir()) == ["0000", "0001"]
    killed = _summary(out / "points" / f"{seen['killed']:04d}")
    assert killed["status"] == "finished" and killed["resumed_from"] > 0  # from its checkpoint
    assert killed["t"] == pytest.approx([0.3, 1.2][seen["killed"]])
    assert seen["finished"], "no point had finished when the worker was killed"
    for j, stamps in seen["finished"].items():
        assert _stamps(out / "points" / f"{j:04d}") == stamps  # not recomputed
    client.wait_for_workers(2, timeout=30)  # the nanny restarts the killed worker


def test_a_failing_point_is_recorded_and_the_others_go_on(client, tmp_path):
    """A pin of one edge in z only leaves in-plane rigid motions free: that point's static
    solve raises a SolverError (RigidMotionError); the points pinned in x, y, z still run."""
    pinned = tmp_path / "pinned.toml"
    pinned.write_text(STRIP.replace('type = "clamp"', 'type = "pin"'))
    parameters = {"constraints[0].components": ["xyz", "z", "xyz"], "material.xi": [0.1, 0.1, 0.2]}
    log = io.StringIO()
    out = tmp_path / "sweep"
    result = sweep(
        str(pinned), parameters, mode="zip", out=out, scheduler=client, static=True, stream=log, interval=3600
    )
    table = result.table
    assert list(table["status"]) == ["finished", "failed", "finished"]
    assert table["error"][1].startswith("RigidMotionError: the constraints leave")
    assert _summary(out / "points" / "0001")["status"] == "failed"
    # free to swing about the pinned edge, the strip of length 2 hangs straight down
    assert -2.05 < table["lowest_point"][0] < -1.95 and -2.05 < table["lowest_point"][2] < -1.95
    assert "point 1 (constraints[0].components=z, material.xi=0.1): failed: RigidMotionError" in log.getvalue()
    assert "sweep: 3/3 done, 0 running, 1 failed" in log.getvalue()
    again = sweep(str(pinned), parameters, mode="zip", out=out, scheduler=client, static=True, progress=False)
    assert again.computed == [] and again.failed == [1]  # a failure is a result: kept, not retried


@pytest.mark.parametrize(
    "parameters, message",
    [
        ({"material.xii": [1, 2]}, "material.xii: unknown key; did you mean 'xi'?"),
        ({"materal.xi": [1]}, "materal: unknown key; did you mean 'material'?"),
        ({"material.xi": ["abc"]}, "sweep parameter material.xi = 'abc': material.xi must be a number"),
        ({"mesh.nodes": [[5, 3], "5x"]}, "mesh.nodes = '5x': mesh.nodes must be a list of 2 numbers"),
        ({"time.integrator": ["newmrk"]}, "is not allowed (did you mean 'newmark'?)"),
        ({"loads[2].g": [[0, 0, 1]]}, "loads[2].g: the scenario has 1 [[loads]] entries"),
        ({}, "an empty sweep"),
        ({"material.xi": []}, "an empty sweep: material.xi has no values"),
    ],
)
def test_bad_parameters_are_refused_by_name(strip, tmp_path, parameters, message):
    with pytest.raises(StudyError) as err:
        sweep(strip, parameters, out=tmp_path / "sweep", progress=False)
    assert message in str(err.value)
    assert not (tmp_path / "sweep").exists()  # refused before the folder is touched


def test_zip_lengths_and_cli_values(strip, tmp_path, capsys):
    with pytest.raises(StudyError, match="same number of values for every field, got material.xi: 2, mesh.nodes: 1"):
        sweep(strip, {"material.xi": [1, 2], "mesh.nodes": ["5x3"]}, mode="zip", out=tmp_path / "s")
    assert parse_values("0.5,1,2") == [0.5, 1, 2]
    assert parse_values("21x21, 31x31") == [[21, 21], [31, 31]]
    assert parse_values("[0, 0, -9.8],[0,0,-1]") == [[0, 0, -9.8], [0, 0, -1]]
    assert parse_values("newmark,true") == ["newmark", True]
    assert main(["sweep", strip, "--set", "material.xi", "--out", str(tmp_path / "c")]) == 2
    assert "--set takes FIELD=V1,V2,..." in capsys.readouterr().err
    assert main(["sweep", strip, "--out", str(tmp_path / "c")]) == 2
    assert "an empty sweep" in capsys.readouterr().err


@pytest.mark.parametrize("missing", ["distributed", "pandas"])
def test_a_missing_study_extra_is_named_before_any_folder_is_made(strip, tmp_path, monkeypatch, missing):
    import builtins
    import importlib.util

    real_find, real_import = importlib.util.find_spec, builtins.__import__

    def absent(name, *args, **kwargs):  # what find_spec says of a package that is not installed
        return None if name == missing else real_find(name, *args, **kwargs)

    def blocked(name, *args, **kwargs):  # and what importing it does
        if name == missing or name.startswith(missing + "."):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(importlib.util, "find_spec", absent)
    monkeypatch.setattr(builtins, "__import__", blocked)
    with pytest.raises(StudyError, match=rf"{missing!r} is not installed: install the 'study' extra"):
        sweep(strip, {"material.xi": [1, 2]}, out=tmp_path / "s", progress=False)
    assert not (tmp_path / "s").exists()


def test_unreachable_scheduler_is_named_within_its_timeout(strip, tmp_path, monkeypatch):
    start = time.perf_counter()
    with pytest.raises(StudyError, match=r"cannot reach the Dask scheduler at 'tcp://127.0.0.1:9' within 1 s"):
        sweep(strip, {"material.xi": [1]}, out=tmp_path / "a", scheduler="tcp://127.0.0.1:9", timeout=1, progress=False)
    assert time.perf_counter() - start < 15
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "tcp://127.0.0.1:9")
    with pytest.raises(StudyError, match="tcp://127.0.0.1:9"):
        sweep(strip, {"material.xi": [1]}, out=tmp_path / "b", timeout=1, progress=False)
    with pytest.raises(StudyError, match="is TLS: set distributed.comm.tls.ca-file"):
        sweep(strip, {"material.xi": [1]}, out=tmp_path / "d", scheduler="tls://127.0.0.1:9", progress=False)
    with pytest.raises(StudyError, match="has no protocol; give tcp://HOST:PORT"):
        sweep(strip, {"material.xi": [1]}, out=tmp_path / "c", scheduler="127.0.0.1:9", progress=False)
    # a sweep that could not start leaves no folder behind, so that the next one (with the address
    # fixed and other settings) is not refused as another sweep's (found by review)
    assert not any((tmp_path / name).exists() for name in "abcd")
    (tmp_path / "e").mkdir()  # an empty folder the user made stays, empty
    with pytest.raises(StudyError, match="has no protocol"):
        sweep(strip, {"material.xi": [1]}, out=tmp_path / "e", scheduler="127.0.0.1:9", progress=False)
    assert (tmp_path / "e").is_dir() and not any((tmp_path / "e").iterdir())
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS")
    sweep(strip, {"material.xi": [1]}, out=tmp_path / "a", static=True, workers=1, progress=False)  # not refused


def test_a_folder_of_another_sweep_is_refused_unless_overwrite(grid, strip, tmp_path):
    _, out, _ = grid
    with pytest.raises(StudyError, match="was made by a different set of parameters .*use --overwrite"):
        sweep(strip, {"material.xi": [0.3]}, out=out, progress=False)
    other = tmp_path / "other.toml"
    other.write_text(STRIP.replace("eta = 10.0", "eta = 11.0"))
    with pytest.raises(StudyError, match="different scenario .*the contents of scenario .strip. changed"):
        sweep(str(other), GRID, out=out, progress=False)
    with pytest.raises(StudyError, match="different run settings"):
        sweep(strip, GRID, out=out, static=True, progress=False)
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "a.txt").write_text("mine")
    with pytest.raises(StudyError, match="not a sweep folder"):
        sweep(strip, GRID, out=tmp_path / "notes", progress=False, overwrite=True)
    assert (tmp_path / "notes" / "a.txt").read_text() == "mine"


def test_overwrite_replaces_a_sweep_and_an_address_reaches_a_cluster(strip, client, tmp_path):
    out = tmp_path / "sweep"
    # the scheduler given by its address (as --scheduler does): a client of its own, closed after
    first = sweep(
        strip, {"material.xi": [0.1]}, out=out, scheduler=client.scheduler.address, progress=False, static=True
    )
    assert first.computed == [0] and first.failed == []
    result = sweep(
        strip, {"material.xi": [0.2, 0.4]}, out=out, scheduler=client, progress=False, static=True, overwrite=True
    )
    assert sorted(result.computed) == [0, 1] and len(load_table(out)) == 2


def test_plot_of_a_sweep(grid, tmp_path, capsys):
    _, out, _ = grid
    png = plot_sweep(out, "material.xi", "lowest_point", tmp_path / "p.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert main(["plot", str(out), "--x", "mesh.nodes", "--y", "elastic_energy"]) == 0
    assert (out / "elastic_energy_vs_mesh.nodes.png").exists()
    assert main(["plot", str(out), "--x", "material.xi", "--y", "lowest_pont"]) == 2
    assert "did you mean 'lowest_point'?" in capsys.readouterr().err
    assert main(["plot", str(out), "--x", "material.eta", "--y", "area"]) == 2
    assert "not a swept field" in capsys.readouterr().err
    with pytest.raises(StudyError, match="not a sweep folder"):
        plot_sweep(tmp_path, "material.xi", "area")


def test_calibration_recovers_a_known_xi(strip, client, tmp_path, capsys):
    """The lowest point of the static hanging strip at xi = 0.137 is the 'measurement'; the
    search over [0.05, 0.5] brackets and recovers that xi."""
    truth = 0.137
    base = load_scenario(strip)
    from cosserat_fem.scenarios import Scenario

    ref = run_scenario(
        Scenario.from_dict(apply(base.raw, "material.xi", truth)),
        tmp_path / "truth",
        static=True,
        render=False,
        progress=False,
    )
    target = ref["metrics"]["lowest_point"]
    fit = calibrate(
        strip,
        "material.xi",
        (0.05, 0.5),
        "lowest_point",
        target,
        out=tmp_path / "cal",
        scheduler=client,
        static=True,
        scale="log",
        rtol=5e-3,
        progress=False,
    )
    assert fit.converged and fit.monotone
    assert fit.bracket[0] <= truth <= fit.bracket[1]
    assert abs(fit.value / truth - 1) < 5e-3  # the issue asks for 2 %
    assert len(fit.evaluations) == 2 * fit.rounds <= 16
    # started again: every evaluation is read back, none is recomputed
    again = calibrate(
        strip,
        "material.xi",
        (0.05, 0.5),
        "lowest_point",
        target,
        out=tmp_path / "cal",
        scheduler=client,
        static=True,
        scale="log",
        rtol=5e-3,
        progress=False,
    )
    assert again.value == fit.value and again.evaluations == fit.evaluations
    with pytest.raises(StudyError, match="the target 5 is outside: widen the bounds"):
        calibrate(
            strip,
            "material.xi",
            (0.05, 0.5),
            "lowest_point",
            5.0,
            out=tmp_path / "c2",
            scheduler=client,
            static=True,
            progress=False,
        )
    with pytest.raises(StudyError, match="did you mean 'lowest_point'"):
        calibrate(strip, "material.xi", (0.05, 0.5), "lowest", 5.0, out=tmp_path / "c3", scheduler=client)
    for args, message in (
        (["--measured-dc", "0.62", "--fabric", "cotton-brodcloth"], "(did you mean 'cotton-broadcloth'?)"),
        (
            ["--measured-dc", "62", "--fabric", "cotton-broadcloth"],
            "--measured-dc must be a drape coefficient between 0",
        ),
        (["--measured-dc", "0.62", "--fabric", "cotton-broadcloth", "--vary", "material.eta"], "varies the bending"),
        (["--measured-dc", "0.62", "--fabric", "cotton-broadcloth", "--disc", "0.4"], "must be smaller than the spec"),
    ):
        assert main(["calibrate", "drape", *args, "--out", str(tmp_path / "cd")]) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "cd").exists()
    args = ["calibrate", "scenario", strip, "--vary", "material.xi=0.05", "--metric", "area", "--target", "1"]
    assert main([*args, "--out", str(tmp_path / "c4")]) == 2
    assert "--vary takes FIELD=LOW,HIGH" in capsys.readouterr().err


def test_the_commands_join_existing_plot_and_calibrate_commands(grid, tmp_path, capsys):
    """Other commands may own 'plot' (of a run folder) and 'calibrate' (fabric tests): a sweep
    folder's plot and the calibrations of this package join them."""
    import argparse

    from cosserat_fem.study.cli import add_commands

    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command", required=True)
    run_plot = sub.add_parser("plot")
    run_plot.add_argument("folder")
    run_plot.set_defaults(func=lambda args: f"run plot of {args.folder}")
    cal = sub.add_parser("calibrate").add_subparsers(dest="test", required=True)
    cal.add_parser("cantilever").set_defaults(func=lambda args: "cantilever")
    add_commands(sub)
    _, out, _ = grid
    args = parser.parse_args(["plot", str(tmp_path)])
    assert args.func(args) == f"run plot of {tmp_path}"
    args = parser.parse_args(["plot", str(out), "--x", "material.xi", "--y", "area", "--out", str(tmp_path / "a.png")])
    assert args.func(args) == 0 and (tmp_path / "a.png").exists()
    args = parser.parse_args(["calibrate", "cantilever"])
    assert args.func(args) == "cantilever"
    drape = ["calibrate", "drape", "--measured-dc", "0.6", "--fabric", "cotton-broadcloth", "--out", str(tmp_path)]
    assert parser.parse_args(drape).func.__name__ == "_calibrate_drape"


def test_the_default_is_a_local_cluster_on_the_loopback(strip, tmp_path, monkeypatch):
    """No scheduler given, none in the environment: a LocalCluster of its own, its scheduler on
    127.0.0.1, closed at the end; no dashboard unless asked for, and then on 127.0.0.1 and its
    address printed."""
    from urllib.error import HTTPError
    from urllib.request import urlopen

    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    seen = {}

    def on_point(index, row):
        from distributed import get_client

        client = get_client()
        seen["scheduler"] = client.scheduler.address
        seen["workers"] = list(client.scheduler_info()["workers"])
        seen["dashboard"] = client.dashboard_link
        try:  # the scheduler's HTTP server is on the loopback in any case; its status page is bokeh's
            with urlopen(client.dashboard_link, timeout=10) as page:
                seen["status"] = page.status
        except HTTPError as exc:
            seen["status"] = exc.code

    def one_point(xi, folder, **kw):
        log = io.StringIO()
        result = sweep(
            strip,
            {"material.xi": [xi]},
            out=tmp_path / folder,
            workers=1,
            static=True,
            stream=log,
            on_point=on_point,
            **kw,
        )
        return result, log.getvalue()

    result, log = one_point(0.1, "s")
    assert list(result.table["status"]) == ["finished"]
    assert seen["scheduler"].startswith("tcp://127.0.0.1:")
    assert [w.rsplit(":", 1)[0] for w in seen["workers"]] == ["tcp://127.0.0.1"]
    assert "dashboard" not in log and "point 0" in log
    assert seen["status"] == 404  # no dashboard unless asked for (the scheduler's start is 0.7 s faster)
    _, log = one_point(0.2, "d", dashboard=True)
    assert seen["dashboard"].startswith("http://127.0.0.1:")
    assert f"Dask dashboard: {seen['dashboard']}" in log and seen["status"] == 200


def test_sweep_and_calibrate_from_the_command_line(strip, client, tmp_path, capsys):
    address = client.scheduler.address
    out = tmp_path / "sweep"
    args = ["sweep", strip, "--set", "material.xi=0.1,0.2", "--static", "--out", str(out), "--scheduler", address]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "point 0 (material.xi=0.1): finished" in printed and "point 1 (material.xi=0.2): finished" in printed
    assert "2 points: 2 run now, 0 already done, 0 failed" in printed
    assert main(args) == 0
    assert "2 points: 0 run now, 2 already done, 0 failed" in capsys.readouterr().out
    # one round only: the bracket of the bounds, not converged (exit status 1), every evaluation printed
    args = ["calibrate", "scenario", strip, "--vary", "material.xi=0.05,0.5", "--metric", "lowest_point"]
    args += ["--target", "-1.0", "--static", "--max-rounds", "1", "--scheduler", address, "--out", str(tmp_path / "c")]
    assert main(args) == 1
    printed = capsys.readouterr().out
    assert "material.xi = " in printed and "NOT converged" in printed
    assert "round 0: material.xi = 0.05 -> lowest_point = -1.5" in printed
    assert "round 0: material.xi = 0.5 -> lowest_point = -0.3" in printed


def test_values_valid_only_together_are_checked_together(strip):
    """constraints[0].components applies to a pin only: on the clamp of the base scenario it is
    refused alone, but swept with constraints[0].type = 'pin' it makes valid points; a value that
    fails on its own is named, a point that is invalid only as a whole is named as a point."""
    from cosserat_fem.study.spec import check, normalize, points

    base = load_scenario(strip)
    params = normalize({"constraints[0].type": ["pin"], "constraints[0].components": ["z", "xyz"]})
    data = check(base, params, points(params))
    assert [d["constraints"][0] for d in data] == [
        {"type": "pin", "where": {"edge": "a1_min"}, "components": c} for c in ("z", "xyz")
    ]
    params = normalize({"constraints[0].type": ["pin", "clamp"], "constraints[0].components": ["z"]})
    with pytest.raises(StudyError) as err:
        check(base, params, points(params))
    assert str(err.value).startswith("sweep parameter constraints[0].components = 'z': constraints[0].components")
    params = normalize({"material.xi": [0.1, -5.0]})
    with pytest.raises(StudyError, match="sweep parameter material.xi = -5.0: material"):
        check(base, params, points(params))


def test_an_interrupted_sweep_continues_where_it_stopped(strip, client, tmp_path):
    """Ctrl-C after the first point: the table marks the rest pending; started again, the sweep
    runs only the points that are not finished."""
    out = tmp_path / "sweep"
    parameters = {"material.xi": [0.05, 0.1, 0.2, 0.4]}

    def stop(index, row):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sweep(strip, parameters, out=out, scheduler=client, static=True, progress=False, on_point=stop)
    table = load_table(out)
    done = [int(p) for p, s in zip(table["point"], table["status"]) if s == "finished"]
    assert len(done) >= 1 and "pending" in set(table["status"])
    deadline = time.monotonic() + 30  # a cancelled point that was running still ends on its worker
    while any(client.processing().values()) and time.monotonic() < deadline:
        time.sleep(0.1)
    stamps = {i: _stamps(out / "points" / f"{i:04d}") for i in done}
    again = sweep(strip, parameters, out=out, scheduler=client, static=True, progress=False)
    assert set(again.reused) >= set(done) and set(again.reused) | set(again.computed) == {0, 1, 2, 3}
    assert not set(again.reused) & set(again.computed)
    assert list(again.table["status"]) == ["finished"] * 4
    assert {i: _stamps(out / "points" / f"{i:04d}") for i in done} == stamps


def test_a_tls_scheduler_with_distributed_security(strip, tmp_path):
    """A tls:// scheduler (certificates made here with openssl): the sweep reaches it through
    distributed's Security; without certificates it is refused by name."""
    import shutil
    import subprocess

    if shutil.which("openssl") is None:
        pytest.skip("openssl not installed")
    from distributed import LocalCluster
    from distributed.security import Security

    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    subprocess.run(
        ["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out", str(cert)]
        + ["-subj", "/CN=localhost", "-days", "1"],
        check=True,
        capture_output=True,
    )
    c, k = str(cert), str(key)
    security = Security(
        tls_ca_file=c,
        tls_client_cert=c,
        tls_client_key=k,
        tls_scheduler_cert=c,
        tls_scheduler_key=k,
        tls_worker_cert=c,
        tls_worker_key=k,
        require_encryption=True,
    )
    cluster = LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        host="127.0.0.1",
        protocol="tls",
        security=security,
        dashboard_address="127.0.0.1:0",
    )
    try:
        address = cluster.scheduler_address
        assert address.startswith("tls://127.0.0.1:")
        result = sweep(
            strip,
            {"material.xi": [0.1]},
            out=tmp_path / "s",
            scheduler=address,
            security=security,
            static=True,
            progress=False,
        )
        assert list(result.table["status"]) == ["finished"]
        with pytest.raises(StudyError, match=f"scheduler '{address}' is TLS: set distributed.comm.tls.ca-file"):
            sweep(strip, {"material.xi": [0.2]}, out=tmp_path / "t", scheduler=address, progress=False)
    finally:
        cluster.close()


def test_the_workers_preload_names_modules_that_exist():
    """cosserat_fem.study.preload warms a fresh worker by importing MODULES: a renamed module
    would make it stop silently, so every name must import."""
    import importlib

    from cosserat_fem.study.preload import MODULES

    for name in MODULES:
        assert importlib.import_module(name) is not None


def test_the_drape_calibration_takes_no_run_settings_it_would_ignore(capsys):
    """The drape test fixes its runs' settings: calibrate drape refuses --t-end and the like
    instead of accepting and ignoring them (found by review)."""
    from cosserat_fem.cli import main

    for flag in (["--t-end", "3"], ["--static"], ["--dt", "0.1"], ["--checkpoint-every", "5"]):
        with pytest.raises(SystemExit) as err:
            main(["calibrate", "drape", "--measured-dc", "0.6", "--fabric", "cotton-broadcloth", "--out", "x", *flag])
        assert err.value.code == 2 and "unrecognized arguments" in capsys.readouterr().err


def test_the_local_clusters_workers_are_forked_unless_told_otherwise(monkeypatch):
    """Forked workers share the imports of the process that starts them (a spawned one imports
    numpy, SciPy, Dask and the package again: docs/sweeps.md); COSSERAT_WORKER_START chooses,
    and a method the platform lacks is refused by name."""

    import sys

    import numpy as np
    import psutil

    from cosserat_fem.study.cluster import worker_start

    monkeypatch.delenv("COSSERAT_WORKER_START", raising=False)
    assert worker_start() == ("fork" if sys.platform.startswith("linux") else "spawn")
    # a process holding more than a quarter of a worker's share of the memory spawns its workers:
    # forked, each would count this process's pages against its own memory limit
    big = np.ones(int(0.3 * psutil.virtual_memory().total / 64 / 8))  # 0.3 x the share of 64 workers
    assert worker_start(64) == "spawn" and worker_start(1) == ("fork" if sys.platform.startswith("linux") else "spawn")
    del big
    monkeypatch.setenv("COSSERAT_WORKER_START", "spawn")
    assert worker_start() == "spawn"
    monkeypatch.setenv("COSSERAT_WORKER_START", "thread")
    with pytest.raises(StudyError, match="COSSERAT_WORKER_START='thread' is not a start method"):
        worker_start()


def test_the_progress_counts_no_task_of_a_paused_worker_as_running():
    """The progress line's running count: per worker at most its threads of the sweep's tasks,
    and none on a worker Dask paused for its memory (its tasks wait; they were counted before)."""
    from cosserat_fem.study.sweep import _running

    class Client:
        def scheduler_info(self):
            return {
                "workers": {
                    "a": {"status": "running", "nthreads": 1},
                    "b": {"status": "paused", "nthreads": 1},
                    "c": {"status": "running", "nthreads": 2},
                }
            }

        def processing(self):
            return {"a": ["p0", "p1", "other"], "b": ["p2"], "c": ["p3", "other", "p4", "p5"]}

    assert _running(Client(), {"p0", "p1", "p2", "p3", "p4", "p5"}) == 1 + 0 + 2
