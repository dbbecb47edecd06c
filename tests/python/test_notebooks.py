"""The example notebooks execute (nbconvert, the python3 kernel on /usr/bin/python3) with the small
budgets of SADFOR_EXAMPLE_BUDGET=small; the committed notebooks carry no outputs."""
import json
import os
import subprocess
import sys

import pytest

from conftest import ROOT, path

NOTEBOOKS = ["figure5_sweep.ipynb", "uq_76mm.ipynb", "pareto_front.ipynb"]


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_executes(name, tmp_path):
    with open(path("examples", name), encoding="utf-8") as f:
        nb = json.load(f)
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert code and all(not c["outputs"] and c["execution_count"] is None for c in code), "committed with outputs"
    # The kernel's own inline backend (an MPLBACKEND from outside would draw nowhere).
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    # The notebooks keep their output directories for the reader; under the test they go with tmp_path.
    (tmp_path / "tmp").mkdir()
    env.update(SADFOR_EXAMPLE_BUDGET="small", SADFOR_SOURCE_DIR=ROOT, TMPDIR=str(tmp_path / "tmp"),
               PYTHONPATH=os.pathsep.join(os.path.abspath(p) for p in sys.path if p and os.path.isdir(os.path.join(p, "sadfor"))))
    p = subprocess.run([sys.executable, "-m", "nbconvert", "--to", "notebook", "--execute", "--ExecutePreprocessor.timeout=300",
                        "--output-dir", str(tmp_path), path("examples", name)], env=env, capture_output=True, text=True,
                       cwd=path("examples"))
    assert p.returncode == 0, p.stderr[-3000:]
    with open(tmp_path / name, encoding="utf-8") as f:
        done = json.load(f)
    outputs = [o for c in done["cells"] if c["cell_type"] == "code" for o in c["outputs"]]
    assert not [o for o in outputs if o["output_type"] == "error"]
    assert any("image/png" in o.get("data", {}) for o in outputs), "no figure drawn"
