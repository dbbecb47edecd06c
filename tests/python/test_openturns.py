"""sadfor.openturns: a 16-point OpenTURNS sample through the bridge equals sadfor.evaluate on the same
documents, in one evaluate call; the uq file's inputs as a ComposedDistribution; the early-arming
limit state's values for every kind of run (never NaN)."""
import copy
import json
import math

import openturns as ot
import pytest

import sadfor
import sadfor.openturns as sot
from conftest import path

UQ = path("tests", "data", "mpi_uq_lhs.json")


def set_dotted(doc, key, value):
    node = doc
    parts = key.split(".")
    for p in parts[:-1]:
        node = node.setdefault(p, {})
    node[parts[-1]] = value


@pytest.fixture
def counted(monkeypatch):
    calls = []
    real = sadfor.evaluate

    def counting(*args, **kwargs):
        calls.append(len(args[0]))
        return real(*args, **kwargs)

    monkeypatch.setattr(sadfor, "evaluate", counting)
    return calls


def test_sixteen_points_of_the_limit_state_equal_evaluate(counted):
    with open(UQ, encoding="utf-8") as f:
        uq = json.load(f)
    X = sot.distribution(UQ)
    ot.RandomGenerator.SetSeed(3)
    sample = X.getSample(16)
    for case in range(2):
        g = sot.limit_state(UQ, case=case, threads=2)
        counted.clear()
        values = g(sample)
        assert counted == [16]
        docs = []
        for x in sample:
            doc = copy.deepcopy(uq["base"])
            for spec, v in zip(uq["inputs"], x):
                set_dotted(doc, spec["key"], float(v))
            doc["launch"] = uq["cases"][case]["launch"]
            docs.append(doc)
        expected = sadfor.evaluate(docs, threads=1)
        threshold = uq["requirement"]["min_calibers"] * uq["cases"][case]["launch"]["caliber_mm"] / 1000
        for r, v in zip(expected, values):
            assert not math.isnan(v[0])
            assert v[0] == sot.early_arming_g(r, threshold)
            if r["status"] == "armed":
                assert v[0] == r["safety_distance_m"] - threshold


def test_function_outputs_per_case_equal_evaluate(counted):
    launches = [{"spin_rpm": 18000, "muzzle_velocity_mps": 900}, {"spin_rpm": 12000, "muzzle_velocity_mps": 600, "caliber_mm": 57}]
    base = {**sadfor.default_document()}
    base["model"] = {**base["model"], "rel_tol": 1e-5}
    f = sot.function(["design.b_mm", "design.lambda_deg"], ["safety_distance_m", "max_force_N.Pn"], base=base, cases=launches)
    assert f.getOutputDimension() == 4
    sample = ot.Sample([[4.15 + 0.01 * i, 92 + 0.25 * i] for i in range(16)])
    counted.clear()
    out = f(sample)
    assert counted == [32]
    for i, x in enumerate(sample):
        for c, launch in enumerate(launches):
            doc = copy.deepcopy(base)
            doc["launch"] = launch
            r = sadfor.simulate(doc, **{"design.b_mm": x[0], "design.lambda_deg": x[1]})
            assert out[i, 2 * c] == r["safety_distance_m"]
            assert out[i, 2 * c + 1] == r["max_force_N"]["Pn"]
    assert f([4.2, 93.0])[0] == sadfor.simulate(copy.deepcopy(base) | {"launch": launches[0]},
                                                **{"design.b_mm": 4.2, "design.lambda_deg": 93.0})["safety_distance_m"]


def test_distribution_of_a_uq_file():
    X = sot.distribution(UQ)
    assert X.getDimension() == 3
    assert list(X.getDescription()) == ["design.b_mm", "design.lambda_deg", "model.mu"]
    b, lam, mu = (X.getMarginal(i) for i in range(3))
    assert b.getName() and b.getMean()[0] == pytest.approx(4.25) and b.getStandardDeviation()[0] == pytest.approx(0.01 / 3)
    assert lam.getMean()[0] == pytest.approx(94.57) and lam.getStandardDeviation()[0] == pytest.approx(0.1 / 3)
    assert mu.getRange().getLowerBound()[0] == pytest.approx(0.05) and mu.getRange().getUpperBound()[0] == pytest.approx(0.15)
    with open(path("studies", "uq_76mm.json"), encoding="utf-8") as f:
        assert sot.distribution(json.load(f)).getDimension() == 12


def test_correlated_inputs_have_a_normal_copula():
    with open(UQ, encoding="utf-8") as f:
        uq = json.load(f)
    uq["correlation"] = [[1, 0.5, 0], [0.5, 1, 0], [0, 0, 1]]
    X = sot.distribution(uq)
    assert X.getCopula().getImplementation().getClassName() == "NormalCopula"
    assert X.getCopula().getShapeMatrix()[0, 1] == pytest.approx(0.5)


def test_early_arming_g_for_every_kind_of_run():
    t = 30.4
    assert sot.early_arming_g({"status": "armed", "safety_distance_m": 35.9}, t) == pytest.approx(5.5)
    assert sot.early_arming_g({"status": "armed", "safety_distance_m": t}, t) == 0.0
    assert sot.early_arming_g({"status": "runaway", "safety_distance_m": 4.5}, t) == pytest.approx(4.5 - t)
    assert sot.early_arming_g({"status": "runaway", "safety_distance_m": 40.0}, t) == sot.RUNAWAY_BEYOND_THRESHOLD_M < 0
    assert sot.early_arming_g({"status": "tooth_skip", "safety_distance_m": None}, t) == -t
    for dud in ("stalled", "jam", "event_limit", "time_limit"):
        assert sot.early_arming_g({"status": dud, "safety_distance_m": None}, t) == t
    for invalid in ("penetration", "invalid_input"):
        assert sot.early_arming_g({"status": invalid}, t) == -t


def test_the_form_example_runs_and_reports_both_counts(tmp_path):
    import subprocess
    import sys
    report = tmp_path / "form.json"
    p = subprocess.run([sys.executable, path("examples", "openturns_form.py"), "--is-samples", "64", "--block", "32",
                        "--form-iterations", "3", "--uq-samples", "16", "--uq-replicates", "1", "--json", str(report)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    r = json.loads(report.read_text())
    assert r["importance_sampling"]["evaluations"] == 64
    assert r["sadfor_uq"]["evaluations"] == 16
    assert r["form"]["evaluations"] > 0 and 0 < r["importance_sampling"]["probability"] < 1


def test_function_gives_no_arming_distance_to_a_dud_and_refuses_unknown_keys():
    """A stall has no safety distance (NaN, not the 0 the command line reports for its end), a typo'd
    key is refused when the function is made rather than NaN at every point, and an integer key
    takes the point's value rounded."""
    f = sot.function(["model.mu"], ["safety_distance_m", "status_is_not_a_number"])
    stalled, armed = f([0.9]), f([0.1])
    assert math.isnan(stalled[0]) and math.isnan(stalled[1])
    assert armed[0] == sadfor.simulate(**{"model.mu": 0.1})["safety_distance_m"]
    with pytest.raises(sadfor.InputError, match="model.muu"):
        sot.function(["model.muu"], ["safety_distance_m"])
    teeth = sot.function(["design.n_teeth"], ["safety_distance_m"])
    assert teeth([22.0])[0] == sadfor.simulate()["safety_distance_m"]


def test_bad_case_and_thread_arguments_are_refused_when_the_function_is_made():
    """A negative case took the last one silently, and a bad thread count surfaced only at the first
    evaluation as an OpenTURNS RuntimeError."""
    for bad in (-1, 99, "0", 0.0, True):
        with pytest.raises(ValueError, match="case: value"):
            sot.limit_state(UQ, case=bad)
    with pytest.raises(ValueError, match="threads: value"):
        sot.limit_state(UQ, threads=-1)
    with pytest.raises(ValueError, match="threads: value"):
        sot.function(["model.mu"], ["safety_distance_m"], threads=0)
