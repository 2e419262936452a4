"""Campaigns: reproducible across workers and executors, resumable after SIGKILL, robust
to failing runs, strict about their files."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from formation_mj import simulation
from formation_mj.campaigns.campaign import load_campaign
from formation_mj.campaigns.runner import read_records, run_campaign
from formation_mj.cli import main
from helpers import PAPER_SCENE, ROOT

CAMPAIGN = f"""
name = "tiny"
base = "{PAPER_SCENE}"
plant = "model"
replicates = 2
seed = 3

[set]
"simulation.duration_s" = 2.0
disturbances = [{{ vessel = "vessel2", axis = "y", kind = "random", bound = 0.0, frequency_hz = 1.0 }}]

[[grid]]
name = "delta"
keys = ["disturbances[0].bound"]
values = [0.0, 0.1, 0.3]

[report]
x = "delta"
"""


@pytest.fixture
def campaign_file(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(CAMPAIGN)
    return path


def _csv(out):
    return (out / "results.csv").read_text()


@pytest.mark.slow
def test_same_results_with_one_and_two_workers_and_dask(campaign_file, tmp_path):
    outs = {name: tmp_path / name for name in ("one", "two", "dask")}
    assert main(["campaign", str(campaign_file), "--out", str(outs["one"]), "--quiet"]) == 0
    assert main(["campaign", str(campaign_file), "--out", str(outs["two"]), "--workers", "2", "--quiet"]) == 0
    assert main(["campaign", str(campaign_file), "--out", str(outs["dask"]), "--workers", "2",
                 "--scheduler", "local", "--quiet"]) == 0
    reference = _csv(outs["one"])
    assert reference.count("\n") == 7  # header + 6 runs
    assert _csv(outs["two"]) == reference
    assert _csv(outs["dask"]) == reference
    for name in ("ultimate_bound.png", "settle_times.png", "peak_inputs.png"):
        assert (outs["one"] / name).read_bytes()[:4] == b"\x89PNG"


def test_every_grid_point_gets_the_same_samples_and_seeds(tmp_path):
    """Common random numbers: a grid over laws (or anything) compares them on the same
    starts and the same disturbance draws."""
    path = tmp_path / "laws.toml"
    path.write_text(f"""
name = "laws"
base = "{PAPER_SCENE}"
plant = "model"
samples = 3
replicates = 2
[[grid]]
name = "law"
keys = ["controller.law"]
values = ["paper", "cascade", "los"]
[[sample]]
name = "x1"
key = "vessels[1].position_m"
low = [-3.0, -3.0]
high = [3.0, 3.0]
""")
    campaign = load_campaign(path)
    assert len(campaign) == 3 * 3 * 2
    per_point = [[campaign.run(point * 6 + r) for r in range(6)] for point in range(3)]
    for r in range(6):
        runs = [per_point[point][r] for point in range(3)]
        assert [run.parameters["law"] for run in runs] == ["paper", "cascade", "los"]
        assert len({str(run.assignments["vessels[1].position_m"]) for run in runs}) == 1
        assert len({run.assignments["simulation.seed"] for run in runs}) == 1
    assert len({str(per_point[0][r].assignments["vessels[1].position_m"]) for r in range(6)}) == 6


@pytest.mark.slow
def test_a_run_matches_the_same_scene_run_alone(campaign_file, tmp_path):
    campaign = load_campaign(campaign_file)
    records = run_campaign(campaign, tmp_path / "out", progress=None)
    spec = campaign.run(5)
    alone = simulation.run(campaign.scene(spec), "model")
    assert records[5]["parameters"] == {"delta": 0.3, "replicate": 1}
    final = records[5]["summary"]["followers"]["vessel2"]["final_position_error_m"]
    assert final == float(alone.trajectory.formation_error[-1, 1])
    assert records[4]["summary"] != records[5]["summary"]  # replicates differ by their seed


@pytest.mark.slow
def test_sigkill_then_resume_records_every_run_exactly_once(campaign_file, tmp_path):
    slow = campaign_file.read_text().replace('"simulation.duration_s" = 2.0', '"simulation.duration_s" = 6.0')
    campaign_file.write_text(slow)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "formation_mj.cli", "campaign", str(campaign_file), "--out", str(out), "--quiet"]
    process = subprocess.Popen(command, cwd=ROOT, start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / "records").glob("run_*.json"))) < 2:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    killed_with = len(list((out / "records").glob("run_*.json")))
    assert 2 <= killed_with < 6
    for path in (out / "records").glob("run_*.json"):
        json.loads(path.read_text())  # every record is whole
    assert main(["campaign", str(campaign_file), "--out", str(out), "--quiet"]) == 0
    records = read_records(out)
    assert sorted(records) == list(range(6))
    assert len(list((out / "records").glob("run_*.json"))) == 6


def test_a_run_that_raises_is_recorded_and_the_rest_complete(campaign_file, tmp_path, monkeypatch):
    original = simulation.run

    def flaky(scene, plant="mujoco", **kwargs):
        # run index 2: grid point 1 (delta = 0.1), replicate 0 (seed 3 + 0)
        if scene.simulation.seed == 3 and scene.disturbances[0].bound == 0.1:
            raise RuntimeError("injected failure")
        return original(scene, plant, **kwargs)

    monkeypatch.setattr(simulation, "run", flaky)
    records = run_campaign(load_campaign(campaign_file), tmp_path / "out", progress=None)
    assert records[2]["status"] == "error" and "injected failure" in records[2]["error"]
    assert [r["status"] for i, r in records.items() if i != 2] == ["ok"] * 5
    assert main(["report", str(tmp_path / "out")]) == 2  # no campaign.json: not a campaign folder
    (tmp_path / "out" / "campaign.json").write_text(json.dumps({"runs": 6, "report_x": "delta"}))
    assert main(["report", str(tmp_path / "out")]) == 0
    assert "injected failure" in _csv(tmp_path / "out")


@pytest.mark.parametrize(
    "edit, key, problem",
    [
        (lambda t: t + '\ncolour = "red"\n', "colour", "unknown key"),
        (lambda t: t.replace('plant = "model"', 'plant = "gazebo"'), "plant", "must be one of"),
        (lambda t: t.replace(f'base = "{PAPER_SCENE}"', 'base = "nowhere.toml"'), "base", "base scene not found"),
        (lambda t: t.replace("values = [0.0, 0.1, 0.3]", "values = []"), "grid[0].values", "non-empty array"),
        (lambda t: t.replace('keys = ["disturbances[0].bound"]', 'keys = ["disturbances[4].bound"]'),
         "disturbances[4].bound", "has no element 4"),
        (lambda t: t.replace("values = [0.0, 0.1, 0.3]", "values = [0.0, -0.1]"), "disturbances[0].bound",
         "must be >= 0"),
        (lambda t: t.replace("replicates = 2", "replicates = 0"), "replicates", "must be >= 1"),
        (lambda t: t.replace('x = "delta"', 'x = "speed"'), "report.x", "must name an axis"),
        (lambda t: t + '\n[[sample]]\nname = "p"\nkey = "vessels[1].position_m"\nlow = [1.0, 1.0]\nhigh = [0.0, 2.0]\n',
         "sample[0].low", "low <= high"),
        (lambda t: t.replace("[set]", "[set\n"), None, "not valid TOML"),
        (lambda t: t.replace('name = "tiny"', 'name = "x/../../../escaped"'), "name", "must be a plain name"),
    ],
    ids=["unknown-key", "bad-plant", "missing-base", "empty-values", "bad-index", "invalid-run-scene",
         "zero-replicates", "bad-report-axis", "low-above-high", "unreadable", "path-in-name"],
)
def test_bad_campaign_file_is_one_line_and_exit_2(campaign_file, tmp_path, capsys, edit, key, problem):
    campaign_file.write_text(edit(CAMPAIGN))
    assert main(["campaign", str(campaign_file), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0]
    assert str(campaign_file) in err[0] and problem in err[0]
    if key:
        assert key in err[0]


def test_shipped_campaigns_load():
    for path in sorted((ROOT / "scenes" / "campaigns").glob("*.toml")):
        assert len(load_campaign(path)) >= 1, path


def test_a_campaign_axis_sweeps_the_yaw_law(tmp_path, capsys):
    """One campaign compares yaw laws: each run's summary names the law it ran, and a bad
    law name is a one-line campaign error before anything runs."""
    path = tmp_path / "laws.toml"
    path.write_text(f"""
name = "laws"
base = "{PAPER_SCENE}"
plant = "model"

[set]
"simulation.duration_s" = 1.0

[[grid]]
name = "law"
keys = ["controller.yaw_law"]
values = ["literal", "bounded", "backstepping"]
""")
    out = tmp_path / "out"
    assert main(["campaign", str(path), "--out", str(out), "--quiet"]) == 0
    records = read_records(out)
    assert [r["summary"]["yaw_law"] for _, r in sorted(records.items())] == ["literal", "bounded", "backstepping"]
    assert [r["parameters"]["law"] for _, r in sorted(records.items())] == ["literal", "bounded", "backstepping"]
    path.write_text(path.read_text().replace('"bounded"', '"gentle"'))
    capsys.readouterr()
    assert main(["campaign", str(path), "--out", str(tmp_path / "bad"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "controller.yaw_law" in err[0] and "gentle" in err[0]


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    errors = [line for line in err if line.startswith("formation-mj: error:")]
    assert len(errors) == 1 and "Traceback" not in "\n".join(err)
    return errors[0]


@pytest.mark.slow
def test_a_folder_of_another_or_an_edited_campaign_is_refused_unless_fresh(campaign_file, tmp_path, capsys):
    """Same run count, other content: refused with one line (the first version resumed it
    and reported the first campaign's numbers); --fresh discards the old records."""
    out = tmp_path / "out"
    assert main(["campaign", str(campaign_file), "--out", str(out), "--quiet"]) == 0
    first = read_records(out)
    edited = tmp_path / "edited.toml"
    edited.write_text(CAMPAIGN.replace('"simulation.duration_s" = 2.0', '"simulation.duration_s" = 1.5'))
    (out / "by_old_axis.csv").write_text("a table of the first campaign's report\n")
    (out / "settle_times.pdf").write_bytes(b"%PDF the first campaign's figure")
    files = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file() and p.name != ".lock"}
    capsys.readouterr()
    assert main(["campaign", str(edited), "--out", str(out), "--quiet"]) == 2
    error = _one_line_error(capsys)
    assert "holds the records of another campaign" in error and "changed: set.simulation.duration_s" in error
    assert read_records(out) == first  # nothing touched: not a record, not the campaign's copy
    assert {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file() and p.name != ".lock"} == files
    assert main(["campaign", str(out / "campaign.toml"), "--out", str(out), "--quiet"]) == 0  # the copy still resumes
    assert main(["campaign", str(edited), "--out", str(out), "--quiet", "--fresh"]) == 0
    again = read_records(out)
    assert sorted(again) == list(range(6))
    assert all(r["summary"]["simulated_s"] == 1.5 for r in again.values())
    assert not (out / "by_old_axis.csv").exists() and not (out / "settle_times.pdf").exists()


@pytest.mark.slow
def test_a_record_made_by_another_run_or_damaged_is_named_and_run_again(campaign_file, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["campaign", str(campaign_file), "--out", str(out), "--quiet"]) == 0
    good = {i: (out / "records" / f"run_{i:05d}.json").read_text() for i in range(6)}
    records = out / "records"
    foreign = json.loads(good[1])
    foreign["fingerprint"] = "0" * 64  # a record that some other run produced
    (records / "run_00001.json").write_text(json.dumps(foreign))
    (records / "run_00002.json").write_text(good[2][: len(good[2]) // 2])  # truncated
    missing = json.loads(good[3])
    del missing["parameters"]
    (records / "run_00003.json").write_text(json.dumps(missing))
    (records / "run_00004.json").write_text("\x00\xff not json")
    listed = json.loads(good[5])
    listed["parameters"] = []  # its fingerprint intact, its parameters of the wrong type
    (records / "run_00005.json").write_text(json.dumps(listed))
    capsys.readouterr()
    assert main(["report", str(out)]) == 0
    warned = capsys.readouterr().err
    assert all(f"run_0000{i}.json is damaged" in warned for i in (2, 3, 4, 5))
    assert main(["campaign", str(campaign_file), "--out", str(out), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "run_00001.json was made by another run" in err and "run_00002.json is damaged" in err
    for i in range(6):  # every run recorded again, identical to the first time but for its wall time
        now, before = json.loads((records / f"run_{i:05d}.json").read_text()), json.loads(good[i])
        now.pop("wall_time_s"), before.pop("wall_time_s")
        now["summary"].pop("wall_time_s"), before["summary"].pop("wall_time_s")
        now["summary"].pop("real_time_factor"), before["summary"].pop("real_time_factor")
        now["summary"].pop("setup_time_s"), before["summary"].pop("setup_time_s")
        assert now == before


@pytest.mark.slow
def test_a_second_campaign_on_a_folder_in_use_is_refused(campaign_file, tmp_path, capsys):
    import fcntl

    out = tmp_path / "out"
    out.mkdir()
    with open(out / ".lock", "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        assert main(["campaign", str(campaign_file), "--out", str(out), "--quiet"]) == 2
        assert "another campaign is running in this folder" in _one_line_error(capsys)
    assert main(["campaign", str(campaign_file), "--out", str(out), "--quiet"]) == 0  # released: it runs


def test_the_fingerprint_follows_the_scene_the_hull_files_and_the_plant(campaign_file, tmp_path):
    import dataclasses

    campaign = load_campaign(campaign_file)
    assert campaign.fingerprint(0) == load_campaign(campaign_file).fingerprint(0)
    assert campaign.fingerprint(0) != campaign.fingerprint(1)  # its own seed and assignments
    assert dataclasses.replace(campaign, plant="mujoco").fingerprint(0) != campaign.fingerprint(0)
    # a copy of the base scene whose hull file is edited
    base = tmp_path / "scene"
    shutil.copytree(ROOT / "models", base / "models")
    text = (ROOT / "scenes" / "paper_triangle.toml").read_text().replace('"../models/', '"models/')
    (base / "paper.toml").write_text(text)
    copied = tmp_path / "copied.toml"
    copied.write_text(CAMPAIGN.replace(str(PAPER_SCENE), str(base / "paper.toml")))
    before = load_campaign(copied).fingerprint(0)
    hull = base / "models" / "paper_linear_vessel.xml"
    hull.write_text(hull.read_text().replace("<!--", "<!-- edited"))
    assert load_campaign(copied).fingerprint(0) != before


def test_the_fingerprint_follows_the_report_window_the_names_the_code_and_a_law_modules_source(
        campaign_file, tmp_path, monkeypatch):
    """What the audit found reused wrongly: an edited ultimate_bound_window, a renamed axis
    or label, an edited law module on the path, edited package code with the same version."""
    from formation_mj.outputs import provenance

    base = load_campaign(campaign_file).fingerprint(0)
    windowed = tmp_path / "windowed.toml"
    windowed.write_text(CAMPAIGN.replace("seed = 3\n", "seed = 3\nultimate_bound_window = 0.5\n"))
    assert load_campaign(windowed).fingerprint(0) != base
    renamed = tmp_path / "renamed.toml"
    renamed.write_text(CAMPAIGN.replace('name = "delta"', 'name = "bound"').replace('x = "delta"', 'x = "bound"'))
    assert load_campaign(renamed).fingerprint(0) != base
    monkeypatch.setattr(provenance, "code_digest", lambda: "0" * 64)  # the package's code edited, same version
    assert load_campaign(campaign_file).fingerprint(0) != base
    monkeypatch.undo()
    (tmp_path / "lawmod_fp.py").write_text("import formation_mj as fm\nclass L(fm.FollowerLaw):\n"
                                           "    def step(self, obs):\n        return 0.0, 0.0\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with_law = tmp_path / "law.toml"
    with_law.write_text(CAMPAIGN.replace("[set]", '[set]\n"controller.law" = "lawmod_fp:L"'))
    first = load_campaign(with_law).fingerprint(0)
    (tmp_path / "lawmod_fp.py").write_text((tmp_path / "lawmod_fp.py").read_text() + "# edited\n")
    assert load_campaign(with_law).fingerprint(0) != first


def test_fingerprinting_a_large_campaign_hashes_the_shared_scene_once(tmp_path, monkeypatch):
    """10,000 runs: the base scene with its files is hashed once, each run adds only its
    own assignments and parameters, and every fingerprint is still distinct (the audit
    measured 149 s at start-up when each run hashed its whole scene)."""
    from formation_mj.campaigns import campaign as campaign_module

    path = tmp_path / "large.toml"
    path.write_text(CAMPAIGN.replace("replicates = 2", "replicates = 2000").replace(
        "values = [0.0, 0.1, 0.3]", "values = [0.0, 0.1, 0.2, 0.3, 0.4]"))
    campaign = load_campaign(path)
    assert len(campaign) == 10_000
    calls = []
    real = campaign_module._scene_content
    monkeypatch.setattr(campaign_module, "_scene_content", lambda *a: calls.append(1) or real(*a))
    prints = {campaign.fingerprint(i) for i in range(len(campaign))}
    assert len(prints) == 10_000 and len(calls) == 1


def test_every_sampled_run_is_validated_before_anything_runs(tmp_path, capsys):
    """A sampled value outside its key's domain in any run, not only the first, is a
    campaign error before the first run (the first version found 2 of 6 at run time)."""
    path = tmp_path / "sampled.toml"
    path.write_text(f"""
name = "sampled"
base = "{PAPER_SCENE}"
plant = "model"
samples = 40
seed = 1

[set]
"simulation.duration_s" = 1.0
disturbances = [{{ vessel = "vessel2", axis = "y", kind = "sinusoid", bound = 0.0, frequency_hz = 1.0 }}]

[[sample]]
name = "bound"
key = "disturbances[0].bound"
low = -0.2
high = 1.0
""")
    load = lambda: load_campaign(path)  # noqa: E731
    from formation_mj.config.scene import SceneError

    with pytest.raises(SceneError, match=r"run [1-9]\d*: .*bound"):  # seeded: run 3, not the first
        load()
    assert main(["campaign", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert not (tmp_path / "out" / "records").exists()


@pytest.mark.slow
def test_an_unreachable_scheduler_is_one_line_and_a_recorded_campaign_needs_none(campaign_file, tmp_path, capsys):
    out = tmp_path / "out"
    bad = "tcp://127.0.0.1:9"  # the discard port: nothing listens there
    assert main(["campaign", str(campaign_file), "--out", str(out), "--quiet", "--scheduler", bad]) == 2
    errors = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(errors) == 1 and "cannot reach the Dask scheduler" in errors[0]
    assert main(["campaign", str(campaign_file), "--out", str(out), "--quiet"]) == 0
    assert main(["campaign", str(campaign_file), "--out", str(out), "--quiet", "--scheduler", bad]) == 0


def _children(pid: int) -> set[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return {int(x) for x in out.split()}


@pytest.mark.slow
def test_sigterm_to_the_campaign_alone_stops_its_workers_at_once(campaign_file, tmp_path):
    """Runs of ~25 s each: without the stop, orphaned workers would finish them first."""
    slow = campaign_file.read_text().replace('"simulation.duration_s" = 2.0', '"simulation.duration_s" = 600.0')
    campaign_file.write_text(slow)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "formation_mj.cli", "campaign", str(campaign_file), "--out", str(out), "--quiet",
               "--workers", "2"]
    process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and len(_children(process.pid)) < 2:
        time.sleep(0.1)
    time.sleep(3.0)  # the workers are inside their first runs
    workers = _children(process.pid)
    assert workers
    process.send_signal(signal.SIGTERM)  # the main process only, as a scheduler or a user's kill would
    assert process.wait(timeout=20) == 143
    assert "campaign stopped by SIGTERM" in process.stderr.read()
    time.sleep(1.0)
    alive = [pid for pid in workers if os.path.exists(f"/proc/{pid}")
             and "zombie" not in Path(f"/proc/{pid}/status").read_text().lower()]
    assert alive == []  # stopped, not left to finish their runs
    assert list((out / "records").glob("run_*.json")) == []  # and no partial record


@pytest.mark.slow
def test_sigterm_with_one_worker_stops_at_once_and_the_resume_matches_an_uninterrupted_campaign(campaign_file, tmp_path):
    """One worker runs in the campaign's own process: the run in flight must be dropped,
    not recorded as failed, and the campaign must stop (exit 143), not carry on."""
    longer = campaign_file.read_text().replace('"simulation.duration_s" = 2.0', '"simulation.duration_s" = 20.0')
    campaign_file.write_text(longer)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "formation_mj.cli", "campaign", str(campaign_file), "--out", str(out), "--quiet"]
    process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 180
    while time.time() < deadline and not list((out / "records").glob("run_*.json")):
        time.sleep(0.05)
    time.sleep(0.5)  # inside the next run
    process.send_signal(signal.SIGTERM)
    assert process.wait(timeout=30) == 143
    assert "campaign stopped by SIGTERM" in process.stderr.read()
    records = read_records(out)
    assert 1 <= len(records) < 6 and all(r["status"] != "error" for r in records.values())
    assert main(["campaign", str(campaign_file), "--out", str(out), "--quiet"]) == 0
    assert main(["campaign", str(campaign_file), "--out", str(tmp_path / "whole"), "--quiet"]) == 0
    assert _csv(out) == _csv(tmp_path / "whole")


@pytest.mark.slow
def test_a_damaged_campaign_json_is_rewritten_and_the_records_still_checked(campaign_file, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["campaign", str(campaign_file), "--out", str(out), "--quiet"]) == 0
    before = read_records(out)
    (out / "campaign.json").write_text('{"runs": 6, "trunc')
    capsys.readouterr()
    assert main(["campaign", str(campaign_file), "--out", str(out), "--quiet"]) == 0
    assert "campaign.json is damaged" in capsys.readouterr().err
    assert read_records(out) == before  # every record matched its fingerprint: none ran again
    assert json.loads((out / "campaign.json").read_text())["identity"] == load_campaign(campaign_file).identity()


def test_grid_points_follow_the_product_order_without_expanding_it(tmp_path):
    import itertools

    path = tmp_path / "grid.toml"
    path.write_text(f"""
name = "grid"
base = "{PAPER_SCENE}"
plant = "model"
replicates = 2
[[grid]]
name = "a"
keys = ["controller.k1"]
values = [1.0, 2.0, 3.0]
[[grid]]
name = "b"
keys = ["controller.k3"]
values = [0.5, 0.7]
[[grid]]
name = "c"
keys = ["controller.lambda1"]
values = [1.5, 2.5]
""")
    campaign = load_campaign(path)
    expected = list(itertools.product([1.0, 2.0, 3.0], [0.5, 0.7], [1.5, 2.5]))
    got = [tuple(campaign.run(i).parameters[k] for k in "abc") for i in range(0, len(campaign), 2)]
    assert got == expected and len(campaign) == 24


@pytest.mark.parametrize("edit, problem", [
    (lambda t: t.replace('low = -0.2', 'low = -0.2').replace("high = 1.0", "high = inf"), "must be finite"),
])
def test_an_infinite_sample_bound_is_a_campaign_error(tmp_path, edit, problem):
    path = tmp_path / "inf.toml"
    path.write_text(edit(f"""
name = "inf"
base = "{PAPER_SCENE}"
plant = "model"
samples = 3
[[sample]]
name = "x"
key = "vessels[1].heading_deg"
low = -0.2
high = 1.0
"""))
    from formation_mj.config.scene import SceneError

    with pytest.raises(SceneError, match=problem):
        load_campaign(path)


@pytest.mark.parametrize("seed", ["1.5", '"7"', "true", "-3"])
def test_the_base_scene_seed_must_be_an_integer(tmp_path, seed):
    from formation_mj.config.scene import SceneError

    base = tmp_path / "base.toml"
    base.write_text(PAPER_SCENE.read_text().replace("seed = 0", f"seed = {seed}").replace('"../models/', f'"{ROOT}/models/'))
    path = tmp_path / "c.toml"
    path.write_text(f'name = "c"\nbase = "{base}"\nplant = "model"\n')
    with pytest.raises(SceneError, match=r"simulation.seed: must be an integer >= 0"):
        load_campaign(path)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("openssl") is None, reason="needs openssl to make a certificate")
def test_a_campaign_runs_on_a_tls_scheduler_with_certificates_from_the_environment(campaign_file, tmp_path):
    """--scheduler tls://... with Dask's own TLS configuration (docs/campaigns.md)."""
    from distributed import LocalCluster
    from distributed.security import Security

    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out", str(cert),
                    "-days", "2", "-subj", "/CN=localhost", "-addext", "subjectAltName=IP:127.0.0.1,DNS:localhost"],
                   check=True, capture_output=True)
    files = {f"tls_{role}_{kind}": str(path) for role in ("client", "scheduler", "worker")
             for kind, path in (("cert", cert), ("key", key))}
    security = Security(tls_ca_file=str(cert), require_encryption=True, **files)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", protocol="tls://",
                      security=security, dashboard_address="127.0.0.1:0") as cluster:
        env = {**os.environ, "DASK_DISTRIBUTED__COMM__REQUIRE_ENCRYPTION": "True",
               "DASK_DISTRIBUTED__COMM__TLS__CA_FILE": str(cert),
               "DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT": str(cert),
               "DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY": str(key)}
        out = tmp_path / "out"
        done = subprocess.run([sys.executable, "-m", "formation_mj.cli", "campaign", str(campaign_file), "--out",
                               str(out), "--quiet", "--scheduler", cluster.scheduler_address],
                              env=env, cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert cluster.scheduler_address.startswith("tls://")
    assert done.returncode == 0, done.stderr[-500:]
    assert sorted(read_records(out)) == list(range(6))


@pytest.mark.slow
def test_the_local_dask_cluster_listens_on_loopback_over_tls(monkeypatch):
    """--scheduler local: loopback and TLS with a certificate of its own (Security.temporary),
    so another local process, without that certificate, cannot run code on its workers."""
    import dataclasses

    import dask.distributed

    from formation_mj.campaigns import runner

    seen = {}

    class Probe(dask.distributed.Client):
        def __init__(self, cluster, *args, **kwargs):
            seen["address"] = cluster.scheduler_address
            seen["encrypted"] = cluster.security.require_encryption
            super().__init__(cluster, *args, **kwargs)

    monkeypatch.setattr(dask.distributed, "Client", Probe)
    campaign = load_campaign(PAPER_SCENE.with_name("campaigns") / "disturbance_sweep.toml")
    tiny = dataclasses.replace(campaign, fixed={**campaign.fixed, "simulation.duration_s": 0.5}, plant="model")
    records = list(runner._dask(tiny, [0], 1, "local"))
    assert records[0]["status"] == "ok"  # the campaign itself runs over TLS
    assert seen["address"].startswith("tls://127.0.0.1:") and seen["encrypted"]


def test_the_law_tables_count_runs_within_0_1_m_and_their_ultimate_error():
    """A run that never meets the settle threshold but holds 0.1 m is not lost in by_*.md
    (issue 19: fair metrics): the group table counts it and reports the last window's error."""
    from formation_mj.campaigns.report import group_table

    def record(law, entry, last):
        follower = {"final_position_error_m": last / 2, "max_error_last_window_m": last, "ultimate_bound_m": last,
                    "peak_abs_tau2": 1.0}
        summary = {"formation_settle_time_s": None, "formation_ball_entry_times_s": {"0.1": entry},
                   "followers": {"v1": follower, "v2": dict(follower, max_error_last_window_m=last / 4)}}
        return {"parameters": {"law": law}, "status": "ok", "summary": summary}

    rows = group_table({0: record("los", 5.0, 0.08), 1: record("los", None, 0.3), 2: record("los", 7.0, 0.06)}, "law")
    (row,) = rows
    assert row["settled"] == 0 and row["within_0.1_m"] == 2 and row["median_time_into_0.1_m_s"] == 6.0
    assert row["median_max_error_last_window_m"] == 0.08


def test_a_sampled_report_axis_is_drawn_as_points_not_a_box_and_count_per_value():
    """200 distinct sampled values used to become 200 boxes, ticks and settle counts piled
    into unreadable text; past MAX_BOX_LEVELS values the runs are points on a numeric axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from formation_mj.campaigns.report import MAX_BOX_LEVELS, _distributions
    from formation_mj.outputs.plots import FigureOptions

    def run(x, settled):
        return {"parameters": {"h": x}, "summary": {"formation_settle_time_s": 1.0 if settled else None,
                                                   "followers": {"v1": {"m": 0.1 + x / 1000}}}}

    options = FigureOptions()
    for n, boxes in ((MAX_BOX_LEVELS, True), (5 * MAX_BOX_LEVELS, False)):
        with options.style():
            fig, ax = plt.subplots()
            series = {"a": [run(float(x), x % 2 == 0) for x in range(n)]}
            _distributions(ax, series, "h", "m", ["v1"], options)
            fig.canvas.draw()
        counts = [t for t in ax.texts if "/" in t.get_text()]
        assert bool(counts) == boxes and (len(counts) == n if boxes else True)
        if not boxes:
            assert len(ax.get_xticks()) < 15 and not ax.patches
            assert sum(len(c.get_offsets()) for c in ax.collections) == n  # every run drawn once
        plt.close(fig)
