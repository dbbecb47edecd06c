"""sadfor.evaluate: the same results as simulate, in input order, for any thread count; DataFrame
input; refusals before any run; Ctrl-C becomes KeyboardInterrupt without losing the process."""
import json
import os
import signal
import threading
import time

import pandas
import pytest

import sadfor
from conftest import exact


def designs(n):
    """n nominal-like designs at plot accuracy: b and lambda over a small grid, all three variants."""
    rows = []
    for i in range(n):
        rows.append({"design.b_mm": 4.15 + 0.01 * (i % 11), "design.lambda_deg": 92.0 + 0.25 * (i % 17),
                     "design.variant": ("V1", "V2", "V3")[i % 3], "model.rel_tol": 1e-5})
    return rows


def documents(rows):
    out = []
    for row in rows:
        doc = sadfor.default_document()
        for key, value in row.items():
            section, name = key.split(".")
            doc[section][name] = value
        out.append(doc)
    return out


def test_results_equal_simulate_in_order_for_any_thread_count():
    rows = designs(24)
    docs = documents(rows)
    one = sadfor.evaluate(docs, threads=1)
    two = sadfor.evaluate(docs, threads=2)
    four = sadfor.evaluate(docs, threads=4)
    assert [exact(r) for r in one] == [exact(r) for r in two] == [exact(r) for r in four]
    assert [exact(r) for r in one] == [exact(sadfor.simulate(**row)) for row in rows]
    assert len({r["arming_time_s"] for r in one}) > 12  # the designs differ, so order is tested


def test_a_dataframe_of_dotted_keys_is_rows_of_overrides():
    rows = designs(9)
    frame = pandas.DataFrame(rows)
    assert [exact(r) for r in sadfor.evaluate(frame, threads=2)] == [exact(r) for r in sadfor.evaluate(documents(rows), threads=1)]
    base = sadfor.default_document()
    base["launch"]["caliber_mm"] = 76
    with_base = sadfor.evaluate(frame, base=base)
    assert [r["safety_distance_calibers"] for r in with_base] == [
        sadfor.simulate(base, **row)["safety_distance_calibers"] for row in rows]


def test_a_bad_document_refuses_the_batch_and_names_it():
    docs = documents(designs(5))
    docs[3]["design"]["b_mm"] = -1.0
    with pytest.raises(sadfor.InputError) as e:
        sadfor.evaluate(docs)
    assert e.value.index == 3
    with pytest.raises(sadfor.InputError) as single:
        sadfor.simulate(docs[3])
    assert str(e.value) == str(single.value)
    marked = sadfor.evaluate(docs, invalid="status")
    assert marked[3] == {"status": "invalid_input", "message": str(single.value)}
    assert exact(marked[2]) == exact(sadfor.simulate(docs[2]))


def test_threads_is_checked():
    for bad in (0, -1, 257, 1.5, True):
        with pytest.raises(ValueError):
            sadfor.evaluate([sadfor.default_document()], threads=bad)
    assert sadfor.evaluate([]) == []


def test_ctrl_c_is_a_keyboard_interrupt_soon_after():
    """SIGINT during a long batch: the interpreter's own handler, the evaluator's cancel flag, then
    KeyboardInterrupt once the runs in flight finish; the module keeps working afterwards."""
    docs = documents(designs(12)) * 200  # about a minute on one thread
    start = time.monotonic()
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        sadfor.evaluate(docs, threads=1)
    timer.join()
    assert time.monotonic() - start < 5
    assert [exact(r) for r in sadfor.evaluate(docs[:2], threads=1)] == [exact(sadfor.simulate(d)) for d in docs[:2]]


def test_the_gil_is_released_while_a_batch_runs():
    """Another Python thread keeps running during evaluate (it could not with the GIL held)."""
    docs = documents(designs(12)) * 20
    done = threading.Event()
    worker = threading.Thread(target=lambda: (sadfor.evaluate(docs, threads=1), done.set()))
    ticks = 0
    worker.start()
    start = time.monotonic()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    elapsed = time.monotonic() - start
    worker.join()
    assert elapsed > 0.2
    assert ticks > 50  # one tick a millisecond or so; with the GIL held there would be one or two


def test_file_names_are_read_as_the_command_line_reads_them(tmp_path):
    good = tmp_path / "good.json"
    doc = documents(designs(1))[0]
    good.write_text(json.dumps(doc))
    assert exact(sadfor.evaluate([str(good)])[0]) == exact(sadfor.simulate(str(good)))
    broken = tmp_path / "broken.json"
    broken.write_text('{"design": {"b_mm": 4.2,}}')
    with pytest.raises(sadfor.InputError) as e:
        sadfor.evaluate([str(good), str(broken)])
    with pytest.raises(sadfor.InputError) as single:
        sadfor.simulate(str(broken))
    assert str(e.value) == str(single.value) and str(broken) in str(e.value) and e.value.index == 1


def test_one_document_and_odd_dataframe_columns_are_refused():
    """A dict or a file name is not a batch (it iterated the keys or the characters); a DataFrame with
    a repeated or non-str column is refused instead of using the last column silently."""
    for one in (sadfor.default_document(), "design.json"):
        with pytest.raises(TypeError, match="wrap it in a list"):
            sadfor.evaluate(one)
    frame = pandas.DataFrame([[4.2, 4.3]], columns=["design.b_mm", "design.b_mm"])
    with pytest.raises(ValueError, match="appear more than once"):
        sadfor.evaluate(frame)
    with pytest.raises(ValueError, match="must be a dotted key"):
        sadfor.evaluate(pandas.DataFrame([[4.2]], columns=[0]))
