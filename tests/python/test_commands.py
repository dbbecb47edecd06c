"""sadfor.study, optimize and uq through the command layer: what they return equals the command
line's outputs for the same file, a dict is the same input as its file, out=None leaves nothing,
out writes the outputs and the log under the command line's resume rules."""
import json
import os

import pandas
import pytest

import sadfor
from conftest import cli_error, exact, path, run_cli

STUDY = path("tests", "data", "mpi_study.json")
UQ = path("tests", "data", "mpi_uq_lhs.json")
OPTIMIZE = path("tests", "data", "mpi_optimize.json")

# What differs between two runs of one input: wall times and where the input file was.
RUN_DEPENDENT = {"seconds", "wall_s", "elapsed_s", "threads", "file", "git_revision", "log_audit"}


def comparable(value):
    if isinstance(value, dict):
        return {k: comparable(v) for k, v in value.items() if k not in RUN_DEPENDENT}
    if isinstance(value, list):
        return [comparable(v) for v in value]
    return value


def load(file):
    with open(file, encoding="utf-8") as f:
        return json.load(f)


def cli_outputs(command, file, tmp_path):
    out = tmp_path / f"cli_{command}"
    run_cli(command, file, "--out", str(out), "--quiet", "--threads", "2")
    return out


def test_study_equals_the_command_line_and_its_dict(tmp_path):
    frame = sadfor.study(STUDY, threads=2)
    expected = pandas.read_csv(cli_outputs("study", STUDY, tmp_path) / "evaluations.csv", float_precision="round_trip")
    pandas.testing.assert_frame_equal(frame, expected, check_exact=True)
    assert len(frame) == 300
    pandas.testing.assert_frame_equal(sadfor.study(load(STUDY), threads=1), expected, check_exact=True)


def test_uq_equals_the_command_line(tmp_path):
    summary = sadfor.uq(UQ, threads=2)
    expected = load(cli_outputs("uq", UQ, tmp_path) / "summary.json")
    assert exact(comparable(summary)) == exact(comparable(expected))
    assert summary["evaluations"] == 96
    assert exact(comparable(sadfor.uq(load(UQ), threads=1))) == exact(comparable(expected))


def test_optimize_equals_the_command_line(tmp_path):
    best = sadfor.optimize(OPTIMIZE, threads=2)
    expected = load(cli_outputs("optimize", OPTIMIZE, tmp_path) / "best.json")
    assert exact(comparable(best)) == exact(comparable(expected))


def test_out_writes_the_outputs_and_keeps_the_resume_rules(tmp_path):
    out = tmp_path / "uq"
    first = sadfor.uq(UQ, out=out, threads=2)
    for name in ("samples.csv", "summary.json", "summary.md", "evaluations.log"):
        assert (out / name).is_file(), name
    assert exact(load(out / "summary.json")) == exact(first)
    line = cli_error("uq", UQ, "--out", str(out), "--quiet")
    with pytest.raises(sadfor.InputError) as e:
        sadfor.uq(UQ, out=out)
    assert str(e.value) == line
    resumed = sadfor.uq(UQ, out=out, resume=True)
    assert exact(comparable(resumed)) == exact(comparable(first))
    assert exact(comparable(sadfor.uq(UQ, out=out, restart=True))) == exact(comparable(first))


def test_in_memory_leaves_no_directory(tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile
    monkeypatch.setattr(tempfile, "tempdir", None)
    sadfor.study(STUDY)
    with pytest.raises(sadfor.InputError):
        sadfor.uq({"name": "x"})
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command,file,change", [
    ("study", STUDY, {"variables": [{"key": "design.lambda_deg", "min": 96, "max": 92, "count": 3}]}),
    ("uq", UQ, {"method": {"name": "lhs", "samples": 0}}),
    ("optimize", OPTIMIZE, {"bounds": {"b_mm": [4.3, 4.15]}}),
    ("study", STUDY, {"no_such_key": 1}),
])
def test_bad_dicts_carry_the_command_lines_message(command, file, change, tmp_path):
    doc = {**load(file), **change}
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    line = cli_error(command, str(bad), "--out", str(tmp_path / "out"), "--quiet")
    with pytest.raises(sadfor.InputError) as e:
        getattr(sadfor, command)(doc)
    assert str(e.value) == line.replace(str(bad), "<dict>")
    assert "<dict>" in str(e.value)


def test_a_dict_with_out_is_run_from_out_and_reruns_from_there(tmp_path):
    out = tmp_path / "uq"
    doc = load(UQ)
    first = sadfor.uq(doc, out=out, threads=2)
    kept = out / "uq.input.json"
    assert first["file"] == str(kept) and load(kept) == doc
    assert exact(comparable(sadfor.uq(doc, out=out, resume=True))) == exact(comparable(first))
    cli = load(cli_outputs("uq", str(kept), tmp_path) / "summary.json")
    assert exact(comparable(cli)) == exact(comparable(first))
    other = {**doc, "method": {**doc["method"], "seed": 8}}
    with pytest.raises(sadfor.InputError) as e:
        sadfor.uq(other, out=out, resume=True)
    assert "uq.input.json of another input" in str(e.value)
    bad = tmp_path / "bad"
    with pytest.raises(sadfor.InputError):
        sadfor.uq({**doc, "method": {"name": "lhs", "samples": 0}}, out=bad)
    assert not (bad / "uq.input.json").exists()


def test_ctrl_c_during_a_command_keeps_the_log_and_resume_finishes_it(tmp_path):
    """SIGINT while a study runs: KeyboardInterrupt, the finished evaluations stay in the log, and
    resume=True gives the outputs of an uninterrupted run."""
    import signal
    import threading
    import time
    study = load(path("studies", "figure5.json"))  # 606 runs: seconds on one thread
    out = tmp_path / "figure5"
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        sadfor.study(study, out=out, threads=1)
    timer.join()
    assert time.monotonic() - start < 5
    logged = [line for line in (out / "evaluations.log").read_text().splitlines() if line.strip()]
    assert 0 < len(logged) < 606 + 5
    assert not (out / "evaluations.csv").exists()
    resumed = sadfor.study(study, out=out, resume=True, threads=2)
    pandas.testing.assert_frame_equal(resumed, sadfor.study(study, threads=2), check_exact=True)


def test_pareto_mode_loads_the_pagmo_module_beside_the_package(tmp_path):
    """NSGA-II runs from the interpreter (the module is looked for beside the package, not beside
    /usr/bin/python3) and the front equals the command line's."""
    doc = load(path("studies", "pareto_76mm.json"))
    doc["pareto"].update(samples=8, nsga2={"population": 8, "generations": 1, "seed": 1})
    file = tmp_path / "pareto_small.json"
    file.write_text(json.dumps(doc))
    front = sadfor.optimize(str(file), threads=2)
    expected = load(cli_outputs("optimize", str(file), tmp_path) / "pareto.json")
    assert exact(comparable(front)) == exact(comparable(expected))
    assert front["points"] and front["hypervolume"]["value"] > 0  # pagmo's hypervolume


def test_a_refused_restart_leaves_the_directorys_input_as_it_was(tmp_path):
    """restart=True with a dict the command refuses must not replace DIR/NAME.input.json: the earlier
    run stays resumable (the adversarial review lost it before)."""
    doc, out = load(STUDY), tmp_path / "d"
    sadfor.study(doc, out=out)
    before = (out / "study.input.json").read_text()
    with pytest.raises(sadfor.InputError):
        sadfor.study(dict(doc, bogus=1), out=out, restart=True)
    assert (out / "study.input.json").read_text() == before
    assert len(sadfor.study(doc, out=out, resume=True)) > 0


def test_a_result_arrives_without_stderr(tmp_path):
    """A process without stderr (sys.stderr None) still gets a command's result; its notice (the tolerance
    check's warning here) is dropped."""
    import subprocess
    code = ("import sys, sadfor; sys.stderr = None; "
            f"r = sadfor.optimize({OPTIMIZE!r}); print(len(r))")
    env = dict(os.environ)
    p = subprocess.run(["/usr/bin/python3", "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert int(p.stdout.strip()) > 0


def test_an_output_that_cannot_be_written_is_an_oserror(tmp_path):
    """A file-size limit (the command line's exit 4): OSError naming what could not be written,
    never InputError, and no result. Python itself ignores SIGXFSZ, so the write fails with EFBIG."""
    import subprocess
    out = tmp_path / "limited"
    code = ("import resource, sadfor\n"
            "resource.setrlimit(resource.RLIMIT_FSIZE, (4096, resource.RLIM_INFINITY))\n"
            "try:\n"
            f"    sadfor.uq({UQ!r}, out={str(out)!r})\n"
            "except sadfor.InputError as e:\n"
            "    print('InputError', e)\n"
            "except OSError as e:\n"
            "    print(type(e).__name__, e)\n")
    p = subprocess.run(["/usr/bin/python3", "-c", code], env=dict(os.environ), capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("OSError "), p.stdout  # not a FileNotFoundError of a missing summary
    assert "evaluations.log" in p.stdout and "File too large" in p.stdout, p.stdout
    assert not (out / "summary.json").exists()
