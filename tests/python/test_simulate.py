"""sadfor.simulate and sadfor.history against `sadfor simulate` bit for bit, version, and the
InputError messages against the command line's exit-2 lines."""
import json
import os

import pandas
import pytest

import sadfor
from conftest import cli_error, exact, path, run_cli

# The committed optimizations' worst cases as simulate documents (76 mm: a given pallet, the paper's law).
DOCUMENTS = [path("results", "optimize_76mm", "best.input.json"), path("results", "optimize_105mm", "best.input.json"),
             path("results", "reliable_105mm", "best.input.json")]


def test_nominal_equals_the_command_line():
    assert exact(sadfor.simulate()) == exact(json.loads(run_cli("simulate").stdout))


@pytest.mark.parametrize("file", DOCUMENTS)
def test_files_and_dicts_equal_the_command_line(file):
    cli = json.loads(run_cli("simulate", file).stdout)
    assert exact(sadfor.simulate(file)) == exact(cli)
    with open(file, encoding="utf-8") as f:
        assert exact(sadfor.simulate(json.load(f))) == exact(cli)


def test_overrides_equal_sets():
    sets = {"design.b_mm": 4.2, "launch.caliber_mm": 76, "design.variant": "V3", "model.rel_tol": 1e-5}
    cli = json.loads(run_cli("simulate", *[a for k, v in sets.items() for a in ("--set", f"{k}={json.dumps(v) if not isinstance(v, str) else v}")]).stdout)
    r = sadfor.simulate(**sets)
    assert exact(r) == exact(cli)
    assert r["input"]["design"]["b_mm"] == 4.2 and r["input"]["design"]["variant"] == "V3"


def test_a_resolved_input_reproduces_its_run():
    """The result's "input" is a simulate document that runs the same simulation again."""
    r = sadfor.simulate(**{"design.lambda_deg": 93.5, "launch.caliber_mm": 57})
    assert exact(sadfor.simulate(r["input"])) == exact(r)


def test_history_equals_the_files_of_history(tmp_path):
    target = tmp_path / "h.csv"
    run_cli("simulate", "--set", "model.rel_tol=1e-5", "--history", str(target))
    history, impacts = sadfor.history(**{"model.rel_tol": 1e-5})
    for frame, file in ((history, target), (impacts, tmp_path / "h.impacts.csv")):
        expected = pandas.read_csv(file, float_precision="round_trip")
        assert list(frame.columns) == list(expected.columns)
        pandas.testing.assert_frame_equal(frame, expected, check_exact=True)
        assert len(frame) > 10
    assert history["t_s"].dtype == "float64"
    text_h, text_i, _ = sadfor._sadfor.history(None, [("model.rel_tol", 1e-5)])
    assert text_h == target.read_text() and text_i == (tmp_path / "h.impacts.csv").read_text()


def test_version_is_the_programs():
    assert sadfor.version_text() + "\n" == run_cli("--version").stdout or sadfor.version_text() == run_cli("--version").stdout
    info = sadfor.version_info()
    assert sadfor.__version__ == info["version"]
    assert info["git_revision"] in run_cli("--version").stdout


# ---- InputError ---------------------------------------------------------------------------------

BAD_DOCUMENTS = [
    {"design": {"b_mm": -4.2}},
    {"design": {"b_mm": "wide"}},
    {"design": {"no_such_key": 1}},
    {"launch": {"spin_rpm": 1e9}},
    {"cases": [], "nlopt_runs": []},
]


@pytest.mark.parametrize("bad", BAD_DOCUMENTS)
def test_input_errors_carry_the_command_lines_message(bad, tmp_path):
    doc = sadfor.default_document()
    for k, v in bad.items():
        doc[k] = {**doc[k], **v} if isinstance(v, dict) and k in doc else v
    file = tmp_path / "bad.json"
    file.write_text(json.dumps(doc))
    line = cli_error("simulate", str(file))
    with pytest.raises(sadfor.InputError) as from_file:
        sadfor.simulate(str(file))
    assert str(from_file.value) == line
    with pytest.raises(sadfor.InputError) as from_dict:
        sadfor.simulate(doc)
    assert str(from_dict.value) == line.replace(str(file), "<dict>")
    assert isinstance(from_dict.value, ValueError)


def test_malformed_file_and_missing_file(tmp_path):
    file = tmp_path / "broken.json"
    file.write_text('{"design": {"b_mm": 4.2,}}')
    for target in (str(file), str(tmp_path / "missing.json")):
        line = cli_error("simulate", target)
        with pytest.raises(sadfor.InputError) as e:
            sadfor.simulate(target)
        assert str(e.value) == line


@pytest.mark.parametrize("key,value", [("design..b_mm", 1), ("design.b_mm.x", 1), ("design.b_mm", -1.0), ("model.rel_tol", 0)])
def test_override_errors_equal_set_errors(key, value):
    line = cli_error("simulate", "--set", f"{key}={json.dumps(value)}")
    with pytest.raises(sadfor.InputError) as e:
        sadfor.simulate(**{key: value})
    assert str(e.value) == line


def test_not_a_json_value():
    with pytest.raises(ValueError):
        sadfor.simulate({"design": {"b_mm": object()}})
    with pytest.raises(sadfor.InputError):
        sadfor.simulate(**{"design.b_mm": float("nan")})


def test_ctrl_c_abandons_a_single_long_run():
    """SIGINT during one slow run (RK4 at its finest step, a heavy pallet: seconds): the core's cancel
    flag abandons it between two steps and KeyboardInterrupt follows at once; the module still works."""
    import signal
    import sys
    import threading
    import time
    if "openturns" in sys.modules:
        pytest.skip("OpenTURNS 1.20 takes SIGINT over once imported (docs/python.md): run this file on its own")
    slow = {"model.integrator": "rk4", "model.rk4_step": 1e-3, "train.pallet_inertia_g_mm2": 1000}
    start = time.monotonic()
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        sadfor.simulate(**slow)
    timer.join()
    assert time.monotonic() - start < 2.0
    assert sadfor.simulate()["status"] == "armed"


def test_self_referential_and_too_deep_documents_are_refused():
    """A dict that holds itself, or nests deeper than a file may (64 levels), is a ValueError, never
    a crash of the interpreter."""
    doc = sadfor.default_document()
    doc["design"]["self"] = doc
    with pytest.raises(ValueError, match="nested deeper than 64 levels"):
        sadfor.simulate(doc)
    deep = node = {}
    for _ in range(100000):
        node["x"] = {}
        node = node["x"]
    with pytest.raises(ValueError, match="nested deeper than 64 levels"):
        sadfor.evaluate([{"junk": deep}])


def test_numpy_values_lone_surrogates_and_numpy_thread_counts():
    """A 0-d numpy array is its value and numpy's integers count threads; a str with a lone
    surrogate (no UTF-8 form) is a ValueError naming where, not a pybind11 cast error."""
    import numpy
    assert sadfor.simulate(**{"design.b_mm": numpy.array(4.2)}) == sadfor.simulate(**{"design.b_mm": 4.2})
    assert len(sadfor.evaluate([sadfor.default_document()], threads=numpy.int64(2))) == 1
    with pytest.raises(ValueError, match="design.variant: a str that is not valid Unicode"):
        sadfor.simulate(**{"design.variant": "V\udcff"})
    with pytest.raises(ValueError, match="lone surrogate"):
        sadfor.simulate({"design": {"V\udcff": 1}})
    for bad in (True, 2.0, numpy.bool_(True), 0, 257):
        with pytest.raises(ValueError, match="threads: value"):
            sadfor.evaluate([sadfor.default_document()], threads=bad)
