"""What `cosserat-fem run` does with a run folder it is pointed at: settings checked before the
folder is touched, a resume that continues only the same run, summaries that keep what the run
reached, static solves under the loads' long-time values, and the files' permissions."""

import json
import os
import signal
import stat
import subprocess
import sys
import time

import pytest

from cosserat_fem.cli import main

STRIP = """
[scenario]
name = "strip"
[mesh]
size = [2.0, 1.0]
nodes = [5, 3]
[material]
eta = 10.0
xi = 0.1
phi = 0.0
[body]
mass = 1.0
damping = 1.0
[[constraints]]
type = "clamp"
where = { edge = "a1_min" }
[[loads]]
type = "gravity"
g = [0.0, 0.0, -1.0]
RAMP
[time]
t_end = 1.0
dt = 0.1
"""


def _scenario(tmp_path, ramp=None, name="strip.toml", extra=""):
    path = tmp_path / name
    path.write_text(STRIP.replace("RAMP", f"ramp = {ramp}" if ramp is not None else "") + extra)
    return str(path)


def _run(*args):
    return main(["run", *map(str, args), "--no-render"])


def _summary(out):
    return json.loads((out / "summary.json").read_text())


def _frames(out):
    return sorted((out / "frames").glob("frame_*.vtu"))


def test_static_solve_takes_ramped_loads_at_their_full_value(tmp_path):
    """A ramp is how a load reaches its value in a run; the static solve is under the loads'
    long-time values, so a ramped load and the same load without ramp give one rest state (it
    used to evaluate the ramp at t = 0 and return the unloaded sheet)."""
    lows = []
    for ramp in (None, 0.5):
        out = tmp_path / f"static-{ramp}"
        assert _run(_scenario(tmp_path, ramp), "--static", "--out", out) == 0
        lows.append(_summary(out)["metrics"]["lowest_point"])
    assert lows[0] < -0.1
    assert abs(lows[1] - lows[0]) <= 1e-12 * abs(lows[0])


def test_a_static_resume_does_not_replace_a_dynamic_run(tmp_path, capsys):
    out = tmp_path / "run"
    scenario = _scenario(tmp_path)
    assert _run(scenario, "--out", out) == 0
    frames = _frames(out)
    assert len(frames) == 11
    assert _run(scenario, "--out", out, "--static", "--resume") == 2
    assert "cannot resume" in capsys.readouterr().err
    assert _frames(out) == frames and _summary(out)["mode"] == "dynamic"


def test_the_fd_variant_is_recorded_checked_on_resume_and_spelled_right(tmp_path, capsys):
    out = tmp_path / "fd"
    scenario = _scenario(tmp_path)
    fd = ("--nodes", "5x4")  # the FD shell needs 4 x 4 nodes or more
    assert _run(scenario, "--out", out, *fd, "--discretization", "fd:paper", "--t-end", 0.5) == 0
    assert _summary(out)["discretization"] == "fd:paper"
    capsys.readouterr()
    assert _run(scenario, "--out", out, *fd, "--discretization", "fd:conservative", "--t-end", 1, "--resume") == 2
    err = capsys.readouterr().err
    assert "cannot resume" in err and "discretization" in err
    assert _run(scenario, "--out", tmp_path / "typo", "--discretization", "fdpaper") == 2
    assert "'fdpaper' is not known (did you mean 'fd:paper'?)" in capsys.readouterr().err
    assert not (tmp_path / "typo").exists()
    # "fd" is the conservative scheme, and the summary says so
    assert _run(scenario, "--out", tmp_path / "fd-default", *fd, "--discretization", "fd", "--t-end", 0.2) == 0
    assert _summary(tmp_path / "fd-default")["discretization"] == "fd:conservative"


def test_resuming_a_finished_run_keeps_its_summary_and_refuses_an_earlier_end(tmp_path, capsys):
    out = tmp_path / "run"
    scenario = _scenario(tmp_path)
    assert _run(scenario, "--out", out) == 0
    before = _summary(out)
    capsys.readouterr()
    assert _run(scenario, "--out", out, "--resume") == 0  # nothing left to do
    assert "resumed from t = 1" in capsys.readouterr().out
    assert _run(scenario, "--out", tmp_path / "new", "--resume") == 0
    assert "no checkpoint in" in capsys.readouterr().out
    after = _summary(out)
    for key in ("t", "energies", "steps", "newton_iterations", "metrics"):
        assert after[key] == before[key], key
    assert after["status"] == "finished" and after["resumed_from"] == pytest.approx(1.0)
    capsys.readouterr()
    assert _run(scenario, "--out", out, "--resume", "--t-end", 0.5) == 2
    assert "already reached t = 1" in capsys.readouterr().err
    assert _summary(out)["time"]["t_end"] == 1.0


def test_the_checkpoint_is_written_after_the_summary_and_history_of_its_frame(tmp_path, monkeypatch):
    """A run killed between two of its files resumes from the checkpoint: every frame the
    checkpoint has passed is already in the summary and the history (a point of a sweep killed
    after its last checkpoint once finished with the summary of the frame before)."""
    import cosserat_fem.run as run_module
    from cosserat_fem.plots import read_history

    out = tmp_path / "run"
    saved = run_module.save_checkpoint
    seen = []

    def checked(folder, checkpoint, *, entries, settings):
        if (folder / "summary.json").exists() and entries:
            summary, history = _summary(folder), read_history(folder)
            seen.append((checkpoint.t, summary.get("t", 0.0), len(entries), summary["frames"]))
            assert summary["frames"] == len(entries) == len(history["frames"])
            assert summary.get("t", 0.0) <= checkpoint.t
        saved(folder, checkpoint, entries=entries, settings=settings)

    monkeypatch.setattr(run_module, "save_checkpoint", checked)
    scenario = _scenario(tmp_path, extra="every = 0.1\n")
    assert _run(scenario, "--out", out, "--checkpoint-every", "1", "--dt", "0.05") == 0
    at_frames = [s for s in seen if s[0] == s[1]]
    assert len(at_frames) == 11 and len(seen) == 21  # t = 0, 0.1, ..., 1 and the steps between


def test_resuming_a_run_killed_after_its_last_checkpoint_gives_the_checkpoints_summary(tmp_path, capsys):
    out = tmp_path / "run"
    scenario = _scenario(tmp_path)
    assert _run(scenario, "--out", out) == 0
    done = _summary(out)
    stale = dict(done, status="running", t=0.9, steps=done["steps"] - 1, newton_iterations=1)
    (out / "summary.json").write_text(json.dumps(stale))  # as if killed before its last summary
    assert _run(scenario, "--out", out, "--resume") == 0
    after = _summary(out)
    assert after["status"] == "finished" and after["t"] == pytest.approx(1.0)
    assert after["steps"] == done["steps"] and after["newton_iterations"] == done["newton_iterations"]
    assert after["energies"] == pytest.approx(done["energies"], rel=1e-12)


def test_bad_settings_leave_the_folder_as_it_was(tmp_path, capsys):
    out = tmp_path / "run"
    scenario = _scenario(tmp_path)
    assert _run(scenario, "--out", out) == 0
    files = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    for bad in (["--overwrite", "--t-end", 0], ["--resume", "--dt", "nan"], ["--overwrite", "--nodes", "1x1"]):
        assert _run(scenario, "--out", out, *bad) == 2, bad
        assert "error:" in capsys.readouterr().err
        assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == files, bad


def test_dt_may_change_on_resume_and_every_may_not_be_shorter_than_dt(tmp_path, capsys):
    out = tmp_path / "run"
    scenario = _scenario(tmp_path)
    assert _run(scenario, "--out", out, "--t-end", 0.5) == 0
    assert _run(scenario, "--out", out, "--resume", "--dt", 0.05, "--t-end", 1.0) == 0
    summary = _summary(out)
    assert summary["t"] == pytest.approx(1.0) and summary["time"]["dt"] == 0.05
    # frames 0.1 apart to t = 0.5; the checkpoint's next frame time (0.6) is kept, then 0.05 apart
    assert len(_frames(out)) == 6 + 1 + 8
    every = _scenario(tmp_path, name="every.toml", extra="every = 0.01\n")
    assert _run(every, "--out", tmp_path / "every") == 2
    assert "time.every = 0.01 is shorter than dt = 0.1" in capsys.readouterr().err


def test_render_names_the_arrays_a_frame_has(tmp_path, capsys):
    out = tmp_path / "run"
    assert _run(_scenario(tmp_path), "--out", out, "--t-end", 0.2) == 0
    capsys.readouterr()
    assert main(["render", str(out), "--out", str(tmp_path / "x.png"), "--scalars", "bogus"]) == 2
    err = capsys.readouterr().err
    assert "no point array 'bogus'" in err and "mean_curvature" in err and "Traceback" not in err


def test_run_files_follow_the_umask(tmp_path):
    out = tmp_path / "run"
    old = os.umask(0o022)
    try:
        assert _run(_scenario(tmp_path), "--out", out, "--t-end", 0.2) == 0
    finally:
        os.umask(old)
    for name in ("summary.json", "result.pvd", "checkpoint.npz", "frames/frame_00000.vtu"):
        assert stat.S_IMODE((out / name).stat().st_mode) == 0o644, name


def test_sigterm_is_an_interruption_that_keeps_the_run(tmp_path):
    """A `kill` (or a scheduler's time limit) saves the last state as Ctrl-C does: exit 143,
    summary "interrupted", and --resume continues to the end."""
    out = tmp_path / "run"
    scenario = _scenario(tmp_path)
    command = [sys.executable, "-m", "cosserat_fem.cli", "run", scenario, "--out", str(out), "--no-render"]
    proc = subprocess.Popen([*command, "--t-end", "1000"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while len(_frames(out)) < 3 and proc.poll() is None:
        assert time.monotonic() < deadline, "the run wrote no frames in time"
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "terminated (SIGTERM)" in err and "Traceback" not in err
    summary = _summary(out)
    assert summary["status"] == "interrupted" and 0 < summary["last_good"]["t"] < 1000
    done = subprocess.run([*command, "--t-end", "2", "--resume"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert _summary(out)["status"] == "finished" and _summary(out)["t"] == pytest.approx(2.0)
