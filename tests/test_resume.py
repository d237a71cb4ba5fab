"""Crash-safe, resumable runs: a run killed with SIGKILL at a random frame and resumed ends where
an uninterrupted run ends, and every file it left on disk is readable."""

import json
import random
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import meshio
import numpy as np

ARGS = ["folds", "--nodes", "6x6", "--t-end", "2.0", "--no-render", "--checkpoint-every", "3"]
FRAMES = 9  # t = 0, 0.25, ..., 2


def _command(out, *extra):
    return [sys.executable, "-m", "cosserat_fem.cli", "run", *ARGS, "--out", str(out), *extra]


def _frames(out):
    folder = out / "frames"
    return sorted(folder.glob("frame_*.vtu")) if folder.is_dir() else []


def _run_and_kill(out, frames_before_kill, timeout=120):
    """Start a run, SIGKILL it once ``frames_before_kill`` frames exist; True if it was killed
    before it finished."""
    proc = subprocess.Popen(_command(out), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + timeout
    try:
        while len(_frames(out)) < frames_before_kill and proc.poll() is None:
            assert time.monotonic() < deadline, "the run wrote no frames in time"
            time.sleep(0.01)
        proc.kill()  # SIGKILL: no handler runs, only what is on disk survives
    finally:
        proc.wait()
    return proc.returncode == -9


def _checkpoint_dofs(out):
    with np.load(out / "checkpoint.npz") as data:
        return data["x"].copy(), json.loads(str(data["meta"]))["t"]


def test_a_killed_run_resumes_to_the_uninterrupted_result(tmp_path):
    reference = tmp_path / "reference"
    subprocess.run(_command(reference), check=True, capture_output=True)

    k = random.Random(20261212).randint(2, FRAMES - 3)  # the frame count at which to kill
    killed = tmp_path / "killed"
    assert _run_and_kill(killed, k), "the run finished before it could be killed"
    assert json.loads((killed / "summary.json").read_text())["status"] == "running"
    # what a killed run leaves is readable: every frame file (temporaries included) or nothing
    for path in (killed / "frames").iterdir():
        if not path.name.startswith("."):
            assert np.all(np.isfinite(meshio.read(path).points))

    # a second run into the folder is refused; --resume continues it
    refused = subprocess.run(_command(killed), capture_output=True, text=True)
    assert refused.returncode == 2 and "--resume" in refused.stderr and "Traceback" not in refused.stderr
    subprocess.run(_command(killed, "--resume"), check=True, capture_output=True)

    x_ref, t_ref = _checkpoint_dofs(reference)
    x, t = _checkpoint_dofs(killed)
    difference = float(np.abs(x - x_ref).max())
    print(f"killed at {k} frames; resumed final dofs differ from the uninterrupted run's by {difference:.3g}")
    assert t == t_ref == 2.0
    assert difference <= 1e-12 * float(np.abs(x_ref).max())
    summary = json.loads((killed / "summary.json").read_text())
    assert summary["status"] == "finished" and summary["frames"] == FRAMES and 0.0 < summary["resumed_from"] < 2.0

    # the frame numbering and the PVD index continue: the same series as the uninterrupted run
    def series(out):
        return [(e.get("timestep"), e.get("file")) for e in ET.parse(out / "result.pvd").getroot().iter("DataSet")]

    assert series(killed) == series(reference) and len(series(killed)) == FRAMES
    assert sorted(p.name for p in (killed / "frames").iterdir()) == [f"frame_{i:05d}.vtu" for i in range(FRAMES)]
    for (_, name), (_, ref_name) in zip(series(killed), series(reference)):
        mesh, ref = meshio.read(killed / name), meshio.read(reference / ref_name)
        assert np.abs(mesh.points - ref.points).max() <= 1e-12 * np.abs(ref.points).max()
        assert all(np.all(np.isfinite(v)) for v in mesh.point_data.values())


def test_resume_refuses_other_settings(tmp_path):
    out = tmp_path / "run"
    subprocess.run(_command(out), check=True, capture_output=True)
    other = [a if a != "6x6" else "5x5" for a in _command(out, "--resume")]
    result = subprocess.run(other, capture_output=True, text=True)
    assert result.returncode == 2
    assert "cannot resume" in result.stderr and "nodes" in result.stderr and "Traceback" not in result.stderr
    # --overwrite replaces the run
    replaced = subprocess.run([a if a != "6x6" else "5x5" for a in _command(out, "--overwrite")], capture_output=True)
    assert replaced.returncode == 0
    assert json.loads((out / "summary.json").read_text())["nodes"] == [5, 5]


def test_two_identical_runs_give_bit_identical_dofs(tmp_path):
    """Determinism: MKL PARDISO's parallel factorisation summed in a varying order (runs differed
    by 1e-13); cosserat_fem.linalg asks MKL for reproducible results (MKL_CBWR=AUTO)."""
    args = ["tablecloth", "--nodes", "13x13", "--t-end", "0.5", "--no-render"]
    finals = []
    for name in ("first", "second"):
        out = tmp_path / name
        subprocess.run(
            [sys.executable, "-m", "cosserat_fem.cli", "run", *args, "--out", str(out)], check=True, capture_output=True
        )
        finals.append(_checkpoint_dofs(out)[0])
    assert np.array_equal(finals[0], finals[1])


def test_the_cli_runs_bdf2_resumes_it_exactly_and_refuses_another_integrator(tmp_path):
    """--integrator replaces the file's; a BDF2 run stopped at t = 1 and resumed to t = 2 ends
    bit for bit where one run to t = 2 ends (the step before travels in checkpoint.npz), and a
    resume with another integrator is refused by name."""
    whole, split = tmp_path / "whole", tmp_path / "split"
    bdf2 = ["--integrator", "bdf2"]
    subprocess.run(_command(whole, *bdf2), check=True, capture_output=True)
    first = [a if a != "2.0" else "1.0" for a in _command(split, *bdf2)]
    subprocess.run(first, check=True, capture_output=True)
    result = subprocess.run(_command(split, "--resume", "--integrator", "newmark"), capture_output=True, text=True)
    assert result.returncode == 2 and "integrator" in result.stderr and "Traceback" not in result.stderr
    subprocess.run(_command(split, "--resume", *bdf2), check=True, capture_output=True)
    with np.load(whole / "checkpoint.npz") as data:
        meta = json.loads(str(data["meta"]))
    assert meta["settings"]["integrator"] == "bdf2" and meta["previous_h"] > 0
    x_whole, t_whole = _checkpoint_dofs(whole)
    x_split, t_split = _checkpoint_dofs(split)
    assert t_whole == t_split == 2.0
    assert np.array_equal(x_whole, x_split)
