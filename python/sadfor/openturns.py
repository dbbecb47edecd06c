"""sadfor as an OpenTURNS model (docs/python.md "OpenTURNS").

    import openturns as ot
    import sadfor.openturns as sot
    X = sot.distribution("studies/uq_76mm.json")       # the uq file's inputs, ComposedDistribution
    g = sot.limit_state("studies/uq_76mm.json")        # g = s - s_min of its first case, in metres
    event = ot.ThresholdEvent(ot.CompositeRandomVector(g, ot.RandomVector(X)), ot.Less(), 0.0)

Every function evaluates a whole OpenTURNS sample with one sadfor.evaluate call (all cores, GIL
released). The limit state is defined everywhere and never NaN: see early_arming_g.
"""
import copy
import math
import os
import tempfile

import openturns as ot

import sadfor

__all__ = ["function", "limit_state", "distribution", "uq_model", "early_arming_g", "RUNAWAY_BEYOND_THRESHOLD_M"]

#: g of a runaway that reaches the arming angle beyond s_min: sadfor uq counts every runaway as
#: early arming whatever its s, so its g is never positive (1 micrometre on the failure side).
RUNAWAY_BEYOND_THRESHOLD_M = -1e-6

_DUD = ("stalled", "jam", "event_limit", "time_limit")


def early_arming_g(result, threshold_m):
    """The early-arming limit state of one run, in metres: failure is g < 0, as sadfor uq's early.

    - armed (a regular arming): s - s_min (s == s_min is inside the window, g = 0 not a failure);
    - runaway: its own s - s_min, at most RUNAWAY_BEYOND_THRESHOLD_M (a runaway is never safe);
    - tooth_skip (a run stopped at its first skip, so without an s of its own): -s_min, as if armed
      at the muzzle;
    - a dud (stalled, jam, event_limit, time_limit): +s_min, never early (its own probability is
      sadfor uq's P(dud));
    - invalid (penetration, or an input the checks refuse): -s_min, counted as a failure, on the safe
      side of an estimate of P(early).
    """
    status = result["status"]
    s = result.get("safety_distance_m")
    if status == "armed" and s is not None:
        return s - threshold_m
    if status == "runaway" and s is not None:
        return min(s - threshold_m, RUNAWAY_BEYOND_THRESHOLD_M)
    if status in _DUD:
        return threshold_m
    return -threshold_m


def _path_value(result, path):
    value = result
    for part in path.split("."):
        if not isinstance(value, dict) or part not in value:
            return math.nan
        value = value[part]
    return math.nan if value is None or isinstance(value, (str, bool)) else float(value)


class _Bridge(ot.OpenTURNSPythonFunction):
    """inputs -> outputs over case documents; one sadfor.evaluate per sample (points x cases)."""

    def __init__(self, keys, integer, case_docs, extractors, names, threads):
        super().__init__(len(keys), len(case_docs) * len(extractors))
        self.setInputDescription(list(keys))
        self.setOutputDescription(list(names))
        self._keys, self._integer, self._docs = list(keys), list(integer), case_docs
        self._extractors, self._threads = extractors, threads

    def _overrides(self, x):
        # An integer input rounds half away from zero, as sadfor uq (std::llround).
        return {k: (int(math.copysign(math.floor(abs(v) + 0.5), v)) if whole else float(v))
                for k, v, whole in zip(self._keys, x, self._integer)}

    def _exec(self, x):
        return self._exec_sample([x])[0]

    def _exec_sample(self, X):
        points = [self._overrides(x) for x in X]
        docs = [d for _ in points for d in self._docs]
        overrides = [p for p in points for _ in self._docs]
        results = sadfor.evaluate(docs, threads=self._threads, overrides=overrides, invalid="status")
        per_point = len(self._docs)
        out = []
        for i in range(len(points)):
            row = []
            for c in range(per_point):
                r = results[i * per_point + c]
                row.extend(extract(r, c) for extract in self._extractors)
            out.append(row)
        return out


def _document(doc):
    if doc is None:
        return sadfor.default_document()
    if isinstance(doc, dict):
        return copy.deepcopy(doc)
    return sadfor._sadfor.read_document(os.fspath(doc))


def function(inputs, outputs, base=None, cases=None, threads=None):
    """An openturns.Function of the dotted input keys `inputs` (set on base as --set does) whose
    outputs are `outputs`, dotted paths into a run's result ("safety_distance_m", "max_force_N.Pn";
    a value the run has not is NaN: the arming time and distances of a run that did not reach the
    arming angle, a dud), for each case. An input key the document does not hold as a number is
    refused at once (InputError); an integer key (design.n_teeth) takes the point's value rounded.
    A point whose input the checks refuse gives NaN outputs.

    base: a simulate document (dict or file; None, the nominal design). cases: None (base's own
    launch), or a list of launch objects ({"spin_rpm": ..., ...}), each replacing base's launch; the
    outputs are then case-major (output c * len(outputs) + k is output k under case c). A sample of N
    points is one sadfor.evaluate call of N x len(cases) runs on `threads` threads (None: all).
    """
    sadfor._threads(threads)
    base_doc = _document(base)
    if cases is None:
        docs, labels = [base_doc], [""]
    else:
        docs, labels = [], []
        for i, launch in enumerate(cases):
            d = copy.deepcopy(base_doc)
            d["launch"] = copy.deepcopy(launch)
            docs.append(d)
            labels.append(f"case{i}:")
    outputs = list(outputs)
    extractors = [(lambda r, c, p=p: _output_value(r, p)) for p in outputs]
    names = [f"{label}{p}" for label in labels for p in outputs]
    return ot.Function(_Bridge(inputs, _input_kinds(inputs, docs[0]), docs, extractors, names, threads))


#: Outputs that only a run that reached the arming angle has (a regular arming or a runaway).
_ARMING_OUTPUTS = ("arming_time_s", "safety_distance_m", "safety_distance_calibers", "revolutions_to_arm")


def _output_value(result, path):
    """A result's value at path; NaN where the run has none, such as the s of a dud (the command
    line reports a stall's end time and distance there, which are not an arming)."""
    if path in _ARMING_OUTPUTS and result.get("status") not in ("armed", "runaway"):
        return math.nan
    return _path_value(result, path)


def _input_kinds(keys, doc):
    """Whether each input key is an integer of the resolved document; a key it does not hold as a
    number is refused here, before any sample (else every point would come back NaN)."""
    keys = list(keys)
    if not keys or any(not isinstance(k, str) for k in keys):
        raise sadfor.InputError(f"inputs: value {keys!r}: must be a non-empty list of dotted keys")
    resolved = sadfor.simulate(doc, **{"model.max_events": 1})["input"]
    kinds = []
    for key in keys:
        value = resolved
        for part in key.split("."):
            value = value.get(part) if isinstance(value, dict) else None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise sadfor.InputError(f"inputs: value {key!r}: not a number of the simulate document (docs/input.md)")
        kinds.append(isinstance(value, int))
    return kinds


def uq_model(uq_file):
    """What a uq file resolves to, read by `sadfor uq`'s own reader: name, base (the resolved base
    document), cases (name, launch, caliber_mm, model, threshold_m), inputs (key, distribution and
    its parameters by the uq file's names, integer, base_value), correlation (of the Gaussian
    copula, or None), min_calibers, threshold_calibers, max_calibers. A dict is read as its file."""
    if isinstance(uq_file, dict):
        with tempfile.TemporaryDirectory(prefix="sadfor-uq-") as tmp:
            file = os.path.join(tmp, "dict.json")
            with open(file, "w", encoding="utf-8") as f:
                f.write(sadfor._sadfor.dump_json(uq_file))
            try:
                return sadfor._sadfor.uq_model(file)
            except sadfor.InputError as e:
                raise sadfor.InputError(str(e).replace(file, "<dict>")) from None
    return sadfor._sadfor.uq_model(os.fspath(uq_file))


def _marginal(m):
    kind = m["distribution"]
    if kind == "normal":
        return ot.Normal(m["mean"], m["std"])
    if kind == "uniform":
        return ot.Uniform(m["lower"], m["upper"])
    if kind == "truncated_normal":
        return ot.TruncatedNormal(m["mean"], m["std"], m["lower"], m["upper"])
    if kind == "lognormal":  # mean and std of the variable itself, as in a uq file
        return ot.ParametrizedDistribution(ot.LogNormalMuSigma(m["mean"], m["std"], 0.0))
    if kind == "triangular":
        return ot.Triangular(m["lower"], m["mode"], m["upper"])
    if kind == "discrete":
        return ot.UserDefined(ot.Sample([[v] for v in m["values"]]), m["weights"])
    raise ValueError(f"unknown distribution {kind!r}")


def distribution(uq_file):
    """The uq file's inputs as an openturns ComposedDistribution: its marginals in input order, with
    the Gaussian copula of its correlation (the correlation of the normal scores, as sadfor uq draws
    them), independent without one."""
    model = uq_model(uq_file)
    marginals = []
    for m in model["inputs"]:
        d = _marginal(m)
        d.setDescription([m["key"]])
        marginals.append(d)
    joint = getattr(ot, "ComposedDistribution", None) or ot.JointDistribution
    if model["correlation"] is None:
        return joint(marginals)
    R = ot.CorrelationMatrix(len(marginals))
    for i, row in enumerate(model["correlation"]):
        for j, v in enumerate(row):
            R[i, j] = v
    return joint(marginals, ot.NormalCopula(R))


def _case_document(model, case):
    """A case's run as sadfor uq builds it: the base, the case's model laid over the base's, the
    case's launch in place of the base's."""
    doc = copy.deepcopy(model["base"])
    doc.setdefault("model", {}).update(copy.deepcopy(case["model"]))
    doc["launch"] = copy.deepcopy(case["launch"])
    return doc


def limit_state(uq_file, case=0, threads=None):
    """The early-arming limit state g = s - s_min (metres) of one launch case of a uq file, as an
    openturns.Function of its inputs (in the file's order); s_min is the case's threshold
    (min_calibers (1 + margin_fraction) times the calibre). Never NaN: early_arming_g. Failure, as
    sadfor uq's early, is g < 0 (ot.Less(), 0.0)."""
    model = uq_model(uq_file)
    if isinstance(case, bool) or not isinstance(case, int) or not 0 <= case < len(model["cases"]):
        raise ValueError(f"case: value {case!r}: must be an integer from 0 to {len(model['cases']) - 1} (the uq file's cases)")
    sadfor._threads(threads)
    c = model["cases"][case]
    threshold = c["threshold_m"]
    keys = [m["key"] for m in model["inputs"]]
    integer = [m["integer"] for m in model["inputs"]]
    extract = [lambda r, _c: early_arming_g(r, threshold)]
    return ot.Function(_Bridge(keys, integer, [_case_document(model, c)], extract, [f"g ({c['name']})"], threads))
