"""sadfor from Python: the simulator, the evaluator and the study, optimize and uq commands of the
C++ libraries, in-process (docs/python.md).

    import sadfor
    r = sadfor.simulate(**{"design.b_mm": 4.2})          # the JSON of `sadfor simulate --set ...`
    history, impacts = sadfor.history()                  # the CSV files of --history, as DataFrames
    results = sadfor.evaluate(docs, threads=2)           # a batch on the oneTBB evaluator, GIL released
    summary = sadfor.uq("studies/tour_uq.json")          # summary.json of `sadfor uq`, run in memory

A bad document raises sadfor.InputError (a ValueError) with the command line's exit-2 message,
"<dict>" standing where the command line names the file. A run's physical outcome (a runaway, a
stall) is its "status", never an exception.
"""
import contextlib
import copy
import fcntl
import io
import json
import operator
import os
import shutil
import sys
import tempfile

from . import _sadfor

__all__ = ["InputError", "simulate", "history", "evaluate", "study", "optimize", "uq", "default_document",
           "version_info", "version_text", "__version__"]

InputError = _sadfor.InputError
InputError.__module__ = "sadfor"
InputError.__doc__ = ("Bad input: str(e) is the command line's one exit-2 line, 'key.path: value V: rule' (the file, "
                      "or <dict>, in front where the command line names it). From evaluate, e.index is the document.")

# optimize's Pareto mode loads the pagmo module from beside the program, which here is the
# interpreter: the build puts a copy beside this package instead (python/CMakeLists.txt).
_sadfor.use_pagmo_module_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), _sadfor.PAGMO_MODULE))


def version_info():
    """What `sadfor --version` reports, as a dict: version, git_revision, model, dependencies."""
    return _sadfor.version_json()


def version_text():
    """The text `sadfor --version` prints."""
    return _sadfor.version_text()


__version__ = version_info()["version"]


def default_document():
    """The nominal simulate document (what `sadfor simulate` runs without a file)."""
    return _sadfor.default_document()


def _source(doc):
    """None (the nominal design), a file name (str or os.PathLike) or a dict."""
    if doc is None or isinstance(doc, dict):
        return doc
    if isinstance(doc, (str, os.PathLike)):
        return os.fspath(doc)
    raise TypeError(f"doc must be None, a file name or a dict, not {type(doc).__name__}")


def simulate(doc=None, **overrides):
    """One run: the dict `sadfor simulate [FILE] --set KEY=VALUE...` prints, bit for bit.

    doc is None (the nominal design), a file name or a dict holding a simulate document; overrides
    are dotted keys applied in order after it, as --set (sadfor.simulate(**{"design.b_mm": 4.2})).
    """
    return _sadfor.simulate(_source(doc), list(overrides.items()))


def _read_csv(text):
    import pandas
    # round_trip: the same doubles as the text, which holds every digit the run computed.
    return pandas.read_csv(io.StringIO(text), float_precision="round_trip")


def history(doc=None, **overrides):
    """(history, impacts): the time history and the impact log of one run as pandas DataFrames, with
    the columns of the files `sadfor simulate --history FILE.csv` writes (FILE.csv, FILE.impacts.csv)."""
    history_csv, impacts_csv, _ = _sadfor.history(_source(doc), list(overrides.items()))
    return _read_csv(history_csv), _read_csv(impacts_csv)


def _threads(threads):
    if threads is None:
        return 0
    whole = None
    if not isinstance(threads, bool) and not (hasattr(threads, "dtype") and threads.dtype.kind == "b"):
        try:
            whole = operator.index(threads)  # int and numpy's integer scalars, never a float
        except TypeError:
            pass
    if whole is None or not 1 <= whole <= 256:
        raise ValueError(f"threads: value {threads!r}: must be an integer from 1 to 256 (None: all hardware threads)")
    return whole


def _batch(docs, base, overrides):
    """The documents and per-document overrides of evaluate's input."""
    if hasattr(docs, "to_dict") and hasattr(docs, "columns"):  # a pandas.DataFrame of dotted keys
        if overrides is not None:
            raise TypeError("overrides is for a list of documents; a DataFrame's rows are its overrides")
        names = list(docs.columns)
        if any(not isinstance(n, str) for n in names):
            raise ValueError(f"DataFrame columns: {names!r}: every column must be a dotted key (a str)")
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            raise ValueError(f"DataFrame columns: {repeated!r} appear more than once: one column per key")
        base_doc = _document(base)
        rows = docs.to_dict("records")
        return [base_doc] * len(rows), [list(row.items()) for row in rows]
    if base is not None:
        raise TypeError("base is for a DataFrame of overrides; a list holds whole documents")
    if isinstance(docs, (dict, str, bytes, os.PathLike)):
        raise TypeError(f"docs: a list of documents or a DataFrame, not one {type(docs).__name__} (wrap it in a list)")
    docs = list(docs)
    for i, d in enumerate(docs):
        try:
            docs[i] = _document(d)
        except InputError as e:
            e.index = i
            raise
    if overrides is None:
        return docs, [[] for _ in docs]
    overrides = [list(o.items()) for o in overrides]
    if len(overrides) != len(docs):
        raise ValueError(f"overrides: {len(overrides)} for {len(docs)} documents: give one dict per document")
    return docs, overrides


def _document(doc):
    if doc is None:
        return default_document()
    if isinstance(doc, dict):
        return doc
    if isinstance(doc, (str, os.PathLike)):
        return _sadfor.read_document(os.fspath(doc))
    raise TypeError(f"a document must be a dict or a file name, not {type(doc).__name__}")


def evaluate(docs, threads=None, base=None, invalid="raise", overrides=None):
    """Runs a batch on the oneTBB evaluator with the GIL released; returns one result dict (as
    simulate's) per document, in input order, the same for any thread count.

    docs is a list of simulate documents (dicts), or a pandas.DataFrame whose columns are dotted
    keys: each row is then that row's overrides on base (a dict or file; None, the nominal design).
    overrides: with a list, one dict of dotted keys per document, applied to it as --set.
    threads: None for all hardware threads. Every document is checked before anything runs; a bad
    one raises InputError (e.index names it), or with invalid="status" gives the result
    {"status": "invalid_input", "message": ...} as a uq sample does. Ctrl-C: no new run starts,
    the runs in flight finish, then KeyboardInterrupt.
    """
    if invalid not in ("raise", "status"):
        raise ValueError(f"invalid: value {invalid!r}: must be \"raise\" or \"status\"")
    doc_list, sets = _batch(docs, base, overrides)
    return _sadfor.evaluate(doc_list, sets, _threads(threads), invalid == "status")


# ---- the logged commands ---------------------------------------------------------------------

_DICT_FILE = "dict.json"


def _absolute_references(doc):
    """A dict's rows_from / base_from relative to the working directory (a file's are relative to
    the file, and the dict is written to a temporary one)."""
    doc = copy.deepcopy(doc)
    for key in ("rows_from", "base_from"):
        if isinstance(doc.get(key), str) and not os.path.isabs(doc[key]):
            doc[key] = os.path.abspath(doc[key])
    return doc


def _write_dict_input(name, doc, out, scratch, restart):
    """The file a dict is run from: a temporary one for out=None; with out, DIR/NAME.input.json, so
    that the outputs name a file that exists and `sadfor NAME DIR/NAME.input.json` reruns it. Returns
    (file, undo): undo() puts back what was there (nothing, or the previous input) when the command
    refuses the run, so a refused call never changes the directory's input."""
    text = _sadfor.dump_json(_absolute_references(doc))
    previous = None
    if out is None:
        file = os.path.join(scratch, _DICT_FILE)
    else:
        file = os.path.join(os.fspath(out), f"{name}.input.json")
        if os.path.exists(file):
            with open(file, encoding="utf-8") as f:
                previous = f.read()
            if previous == text:
                return file, lambda: None
            if not restart:
                raise InputError(f"--out: value {json.dumps(os.fspath(out))}: holds {name}.input.json of another input "
                                 f"(restart=True replaces it and the run)")
    _replace_text(file, text, scratch)
    if previous is None:
        return file, lambda: os.remove(file) if os.path.exists(file) else None
    return file, lambda: _replace_text(file, previous, scratch)


def _replace_text(file, text, scratch):
    partial = os.path.join(scratch, _DICT_FILE + ".partial")
    with open(partial, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(partial, file)


@contextlib.contextmanager
def _python_claim(out):
    """Holds DIR/.sadfor-python.lock (flock) while a dict's input file is written and its command
    runs, so that two calls from Python on one directory cannot undo each other's input file; the
    command's own lock on the directory still decides which run may go on."""
    if out is None:
        yield
        return
    os.makedirs(out, exist_ok=True)
    fd = os.open(os.path.join(os.fspath(out), ".sadfor-python.lock"), os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise InputError(f"--out: value {json.dumps(os.fspath(out))}: another sadfor call is running there") from None
        yield
    finally:
        os.close(fd)


def _run_command(name, file_or_dict, out, threads, resume, restart, progress):
    """Runs the command as `sadfor NAME FILE --out DIR` does and returns (out_dir, status). A dict is
    written to a file first (_write_dict_input); out=None runs into a temporary directory, the
    caller reading the outputs before it is removed (the context manager's exit)."""
    scratch = tempfile.mkdtemp(prefix=f"sadfor-{name}-")
    try:
        if isinstance(file_or_dict, dict):
            with _python_claim(out):
                file, undo = _write_dict_input(name, file_or_dict, out, scratch, restart)
                try:
                    return _command_outputs(name, True, file, out, scratch, threads, resume, restart, progress)
                except InputError:
                    undo()
                    raise
        if isinstance(file_or_dict, (str, os.PathLike)):
            return _command_outputs(name, False, os.fspath(file_or_dict), out, scratch, threads, resume, restart, progress)
        raise TypeError(f"{name}: expected a file name or a dict, not {type(file_or_dict).__name__}")
    except BaseException:
        shutil.rmtree(scratch, ignore_errors=True)
        raise


def _command_outputs(name, from_dict, file, out, scratch, threads, resume, restart, progress):
    """Runs the command from file; its outputs, or InputError with the command line's exit-2 line."""
    out_dir = os.path.join(scratch, "out") if out is None else os.fspath(out)
    status, summary, notice = _sadfor.command(name, file, out_dir, _threads(threads), bool(resume), bool(restart),
                                              bool(progress))

    def named(text):
        if from_dict:
            text = text.replace(file, "<dict>")
        return text.replace(os.path.join(scratch, "out"), "<memory>") if out is None else text

    if status == "bad_input":
        raise InputError(named(notice).rstrip("\n"))
    if status == "write_failed":  # the command line's exit 4: a full disk, a file-size limit
        raise OSError(named(notice).rstrip("\n"))
    if notice and sys.stderr is not None:  # a process started without stderr still gets its result
        sys.stderr.write(named(notice))
    return _Outputs(scratch, out_dir, status)


class _Outputs:
    """A finished command's output directory; the temporary parts go when the with block ends."""

    def __init__(self, scratch, out_dir, status):
        self.scratch, self.out_dir, self.status = scratch, out_dir, status

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        shutil.rmtree(self.scratch, ignore_errors=True)

    def json(self, name):
        with open(os.path.join(self.out_dir, name), encoding="utf-8") as f:
            return json.load(f)


def study(file_or_dict, out=None, threads=None, resume=False, restart=False, progress=False):
    """`sadfor study FILE --out DIR`: returns evaluations.csv as a pandas.DataFrame (one row per run,
    in plan order). With out, every output and the crash-safe log are written there under the
    command line's rules (a non-empty log needs resume or restart); out=None runs in a temporary
    directory that is removed before the call returns."""
    with _run_command("study", file_or_dict, out, threads, resume, restart, progress) as o:
        with open(os.path.join(o.out_dir, "evaluations.csv"), encoding="utf-8") as f:
            return _read_csv(f.read())


def optimize(file_or_dict, out=None, threads=None, resume=False, restart=False, progress=False):
    """`sadfor optimize FILE --out DIR`: returns the content of best.json (pareto.json in Pareto
    mode). A reliability-based design its own verification does not confirm (the command line's exit
    3) is returned as the command reports it, infeasible; out as for study."""
    with _run_command("optimize", file_or_dict, out, threads, resume, restart, progress) as o:
        best = os.path.join(o.out_dir, "best.json")
        return o.json("best.json" if os.path.exists(best) else "pareto.json")


def uq(file_or_dict, out=None, threads=None, resume=False, restart=False, progress=False):
    """`sadfor uq FILE --out DIR`: returns the content of summary.json; out as for study."""
    with _run_command("uq", file_or_dict, out, threads, resume, restart, progress) as o:
        return o.json("summary.json")
