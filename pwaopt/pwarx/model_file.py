"""The model-file codec: every pwaopt model file format, versioned and checksummed JSON (no pickle).

The table :data:`FORMATS` lists the formats, dispatched on the file's
``"format"`` field by :func:`load_model`:

==========================  ==========  =========================================================
``format``                  kind        document
==========================  ==========  =========================================================
``"pwaopt.PWARX"``          ``pwarx``   a :class:`~pwaopt.pwarx.PWARX` (:func:`pwarx_to_dict`)
``"pwaopt.SmoothPWARX"``    ``smooth``  a :class:`~pwaopt.pwarx.SmoothPWARX`: temperature and the
                                        unchanged PWARX document of its hard limit (:func:`smooth_to_dict`)
==========================  ==========  =========================================================

Both hold the classifier's sub-document (``{"kind", "format_version", ...}``
of :meth:`pwaopt.classifiers.Classifier.to_dict`, version
:data:`pwaopt.classifiers.FORMAT_VERSION`), read by
:func:`pwaopt.classifiers.from_dict`.  Files are read by the library's one
JSON reader (:func:`pwaopt.io.read_json`: NaN/Infinity constants and
repeated keys refused), written atomically (:func:`write_json`), and carry
the SHA-256 checksum of their canonical form (:func:`checksum`); floats,
options and matrices are encoded exactly.  A model class is bound to its
format by :func:`model_class`.
"""

from __future__ import annotations

import json
import numbers
import os
import warnings
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from pwaopt import classifiers as _classifiers
from pwaopt._validation import check_limits
from pwaopt.exceptions import ModelFileError
from pwaopt.identification import SwitchedFit, as_method
from pwaopt.io import canonical, checksum, decode_matrix, verify_checksum
from pwaopt.io import read_json as _read_any_json
from pwaopt.output import write_text
from pwaopt.pwarx.layout import regressor_layout

if TYPE_CHECKING:
    from pwaopt.pwarx.estimator import PWARX
    from pwaopt.pwarx.smooth import SmoothPWARX

__all__ = [
    "FILE_FORMAT",
    "FORMATS",
    "FORMAT_VERSION",
    "SMOOTH_FILE_FORMAT",
    "SMOOTH_FORMAT_VERSION",
    "ModelFormat",
    "canonical",
    "checksum",
    "decode_matrix",
    "float_from_json",
    "float_to_json",
    "json_seed",
    "limits_to_json",
    "load_model",
    "model_class",
    "model_from_dict",
    "model_to_dict",
    "options_to_json",
    "pwarx_from_dict",
    "pwarx_to_dict",
    "read_json",
    "read_model",
    "smooth_from_dict",
    "smooth_to_dict",
    "to_json_value",
    "verify_checksum",
    "write_json",
]

#: The ``"format"`` field of a saved model file.
FILE_FORMAT = "pwaopt.PWARX"
#: Version of the file layout written by :meth:`PWARX.save`.
FORMAT_VERSION = 1
#: The ``"format"`` field of a saved smooth model file.
SMOOTH_FILE_FORMAT = "pwaopt.SmoothPWARX"
#: Version of the envelope layout written by :meth:`SmoothPWARX.save`.
SMOOTH_FORMAT_VERSION = 1
_SMOOTH_KEYS = ("format", "format_version", "temperature", "pwarx", "written_by", "sha256")


@dataclass(frozen=True)
class ModelFormat:
    """One model-file format of :data:`FORMATS`.

    Attributes
    ----------
    name : str
        The file's ``"format"`` field.
    version : int
        The ``"format_version"`` this pwaopt reads and writes.
    kind : str
        Its name in ``load_model(..., kinds=...)``.
    title : str
        The model class's name, for messages.
    origin : str
        Where such files come from, for messages (may be empty).
    advice : str
        What to do when a command refuses this kind.
    """

    name: str
    version: int
    kind: str
    title: str
    origin: str
    advice: str


#: Every model-file format, by its ``"format"`` field.
FORMATS: dict[str, ModelFormat] = {
    f.name: f
    for f in (
        ModelFormat(FILE_FORMAT, FORMAT_VERSION, "pwarx", "PWARX", "",
                    "smooth it with SmoothPWARX.from_pwarx(model, temperature) or 'pwaopt refine'"),
        ModelFormat(SMOOTH_FILE_FORMAT, SMOOTH_FORMAT_VERSION, "smooth", "SmoothPWARX", " (of 'pwaopt refine')",
                    "write the refined model's hard limit with 'pwaopt refine --hard OUT_HARD.json'"),
    )
}
#: The model class of each format, bound by :func:`model_class` when the class is defined.
_CLASSES: dict[str, Any] = {}

C = TypeVar("C", bound=type)
M = TypeVar("M")


def model_class(name: str) -> Callable[[C], C]:
    """Class decorator binding a model class to the format ``name`` of :data:`FORMATS`.

    The class reads its documents with ``from_dict(doc)`` and sets
    ``file_format`` to ``name``; :func:`load_model` builds it for such files.
    """
    if name not in FORMATS:
        raise ValueError(f"unknown model file format {name!r}; known: {', '.join(FORMATS)}")

    def bind(cls: C) -> C:
        cls.file_format = name
        _CLASSES[name] = cls
        return cls

    return bind

_TOP_KEYS = ("format", "format_version", "params", "n_u", "theta", "classifier", "fit", "labels",
             "written_by", "sha256")
#: Top-level entries a file may lack (written only when known, so that files without them stay
#: readable by the pwaopt versions before them).
_OPTIONAL_TOP_KEYS = ("divergence_bound",)
_PARAM_KEYS = ("n_models", "na", "nb", "method", "classifier", "regressor", "method_options",
               "classifier_options", "random_state", "output_limits", "refinement", "refinement_options",
               "stable_margin", "classifier_random_state")
#: Entries of ``params`` a file may lack (files written before they existed, or the value of those
#: files, which is then not written): the value they stand for.  Files of pwaopt 0.1 hold models of
#: the thesis's two steps, so a missing ``refinement`` is ``"none"``, not today's default.
_OPTIONAL_PARAMS: dict[str, Any] = {"output_limits": None, "refinement": "none", "refinement_options": None,
                                    "stable_margin": None, "classifier_random_state": None}
_FIT_KEYS = ("method", "cost", "cost_history", "n_iter", "converged", "start_costs", "seconds")
#: Entries of ``fit`` a file may lack: the first step's theta, written only where the refinement changed it
#: (files without it, and those of pwaopt before 2026-12-22, give ``fit_.theta`` as the model's theta).
_OPTIONAL_FIT_KEYS = ("theta",)


def limits_to_json(limits: Any) -> list[float | None] | None:
    if limits is None:
        return None
    lo, hi = check_limits(limits, "output_limits")
    return [None if lo == -np.inf else lo, None if hi == np.inf else hi]


def to_json_value(value: Any, where: str) -> Any:
    """Convert option values to plain JSON (numpy arrays and tuples become lists)."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        v = float(value)
        if not np.isfinite(v):
            raise TypeError(f"{where} is not finite")
        return v
    if isinstance(value, np.ndarray):
        return to_json_value(value.tolist(), where)
    if isinstance(value, (list, tuple)):
        return [to_json_value(v, where) for v in value]
    if isinstance(value, Mapping):
        return {str(k): to_json_value(v, f"{where}[{k!r}]") for k, v in value.items()}
    raise TypeError(f"{where} of type {type(value).__name__} has no JSON form")


def _warn_left_out(what: str, refit: str, stacklevel: int) -> None:
    """Warn that ``what`` has no JSON form and is not saved (``refit``: what a refit would then do)."""
    warnings.warn(f"{what}: it is left out of the saved file (the fitted model is saved in full; only a refit "
                  f"would {refit})", UserWarning, stacklevel=stacklevel + 1)


def options_to_json(options: Mapping[str, Any] | None, name: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in (options or {}).items():
        try:
            out[str(key)] = to_json_value(value, f"{name}[{key!r}]")
        except TypeError as exc:
            _warn_left_out(str(exc), "miss it", 3)
    return out


def float_to_json(v: float) -> float | str:
    v = float(v)
    if np.isfinite(v):
        return v
    return "nan" if np.isnan(v) else ("inf" if v > 0 else "-inf")


def float_from_json(v: Any, key: str) -> float:
    if isinstance(v, str) and v in ("nan", "inf", "-inf"):
        return float(v)
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise ModelFileError(f"{key!r} must be a number, got {v!r}")
    return float(v)


def json_seed(random_state: Any) -> int | None:
    """``random_state`` if it is an int seed (the only kind with a JSON form), else None."""
    if isinstance(random_state, numbers.Integral) and not isinstance(random_state, bool):
        return int(random_state)
    return None


def read_json(path: str | os.PathLike[str]) -> Any:
    """The JSON document of a model file, through :func:`pwaopt.io.read_json`, or ModelFileError.

    A ``path`` that is neither ``str`` nor ``os.PathLike`` is a TypeError (an
    int would otherwise be opened as a file descriptor); a missing file a
    :class:`FileNotFoundError` naming it.
    """
    return _read_any_json(path, what="model file", error=ModelFileError)


def read_model(path: str | os.PathLike[str], decode: Callable[[Any], M]) -> M:
    """``decode(document)`` of the model file at ``path``; every ModelFileError names the path."""
    doc = read_json(path)
    try:
        return decode(doc)
    except ModelFileError as exc:
        raise ModelFileError(f"{os.fspath(path)}: {exc}") from None


def _check_kinds(kinds: Collection[str] | None) -> tuple[str, ...]:
    known = tuple(f.kind for f in FORMATS.values())
    if kinds is None:
        return known
    if isinstance(kinds, str) or not isinstance(kinds, Collection):
        raise TypeError(f"kinds must be a tuple of kind names such as ('pwarx',), got {kinds!r}")
    unknown = [k for k in kinds if k not in known]
    if unknown or not kinds:
        raise ValueError(f"kinds must name at least one of {', '.join(map(repr, known))}, got {tuple(kinds)!r}")
    return tuple(kinds)


def model_from_dict(doc: Any, *, kinds: Collection[str] | None = None) -> Any:
    """The model of any model-file document, dispatched on its ``"format"`` (see :func:`load_model`)."""
    allowed = _check_kinds(kinds)
    if not isinstance(doc, dict):
        raise ModelFileError(f"a model file must hold a JSON object, got {type(doc).__name__}")
    name = doc.get("format")
    fmt = FORMATS.get(name) if isinstance(name, str) else None
    if fmt is None:
        raise ModelFileError(
            f"unknown model file format {doc.get('format')!r}; this pwaopt reads {', '.join(map(repr, FORMATS))}"
        )
    if fmt.kind not in allowed:
        wanted = " or ".join(f.title for f in FORMATS.values() if f.kind in allowed)
        raise ModelFileError(
            f"this is a {fmt.title} model{fmt.origin}, this command needs a {wanted} model: {fmt.advice}"
        )
    return _CLASSES[fmt.name].from_dict(doc)


def load_model(path: str | os.PathLike[str], *, kinds: Collection[str] | None = None) -> Any:
    """Read any pwaopt model file, dispatched on its ``"format"`` field (:data:`FORMATS`).

    Parameters
    ----------
    path : str or os.PathLike
    kinds : collection of str, optional
        The kinds of model the caller accepts: ``"pwarx"`` (a
        :class:`~pwaopt.pwarx.PWARX` file) and ``"smooth"`` (a
        :class:`~pwaopt.pwarx.SmoothPWARX` file); default all.  A file of
        another kind is refused with advice, e.g. ``kinds=("pwarx",)`` for a
        command that needs a hard model refuses a SmoothPWARX file and says
        how to write its hard limit.

    Returns
    -------
    PWARX or SmoothPWARX

    Raises
    ------
    FileNotFoundError
        If the file does not exist (the message names it).
    ModelFileError
        If it is not strict JSON (NaN/Infinity, a repeated key), of an
        unknown format or version or a refused kind, its checksum does not
        match its content, or its content is malformed; the message starts
        with the path.
    TypeError, ValueError
        If ``path`` is not a path or ``kinds`` is not a collection of known kinds.
    """
    _check_kinds(kinds)  # bad arguments before the file is read
    return read_model(path, lambda doc: model_from_dict(doc, kinds=kinds))


def _check_envelope(doc: Any, name: str) -> None:
    """Format, version and checksum of a document of the format ``name``."""
    fmt = FORMATS[name]
    if not isinstance(doc, dict):
        raise ModelFileError(f"a {fmt.title} model file must hold a JSON object, got {type(doc).__name__}")
    if doc.get("format") != name:
        raise ModelFileError(f"not a {fmt.title} model file: 'format' is {doc.get('format')!r}, expected {name!r}")
    version = doc.get("format_version")
    if isinstance(version, bool) or version != fmt.version:
        raise ModelFileError(
            f"unsupported {fmt.title} format_version {version!r}; this pwaopt reads {fmt.version}"
        )


def write_json(doc: Mapping[str, Any], path: str | os.PathLike[str]) -> None:
    """Write ``doc`` as indented JSON through :func:`pwaopt.output.write_text` (checked, atomic)."""
    write_text(path, json.dumps(doc, indent=1, allow_nan=False) + "\n")


def _classifier_options(model: PWARX) -> dict[str, Any] | None:
    """``classifier_options`` as saved: a classifier object's own settings under them.

    A model built with ``classifier=<object>`` is saved under the object's kind, so
    the object's hyperparameters (all but ``random_state`` and ``n_classes``, which
    the PWARX sets) go into the options, or a refit after loading would use the
    kind's defaults; the object's own int ``random_state`` is saved as
    ``classifier_random_state`` (:func:`_classifier_seed`).
    """
    opts = dict(model.classifier_options or {})
    if isinstance(model.classifier, _classifiers.Classifier):
        own = {k: v for k, v in model.classifier.get_params(deep=False).items()
               if k not in ("random_state", "n_classes")}
        opts = {**own, **opts}
    return opts or None


def _saved_seed(random_state: Any, name: str) -> int | None:
    """``random_state`` as saved: an int seed; any other seed (a Generator) is left out with a warning."""
    seed = json_seed(random_state)
    if seed is None and random_state is not None:
        _warn_left_out(f"{name} is a {type(random_state).__name__}, which has no JSON form", "draw other random numbers",
                       4)
    return seed


def _classifier_seed(model: PWARX) -> int | None:
    """The int ``random_state`` of a classifier object, which a refit uses instead of the model's seed."""
    if isinstance(model.classifier, _classifiers.Classifier):
        return _saved_seed(model.classifier.get_params(deep=False).get("random_state"), "the classifier's random_state")
    return None


def pwarx_to_dict(model: PWARX) -> dict[str, Any]:
    """The JSON document of :meth:`PWARX.save` (with its ``sha256`` checksum) of a fitted model.

    Raises
    ------
    ModelFileError
        If the model's parameters were changed after the fit (``set_params``)
        to values :meth:`PWARX.load` would refuse.
    """
    try:
        model._check_params()
    except (TypeError, ValueError) as exc:
        raise ModelFileError(f"the model cannot be saved: its parameters are invalid ({exc}); "
                             "they were changed after the fit") from None
    method = as_method(model.method, model.method_options)  # a method object: its name and options
    params = {
        "n_models": int(model.n_models),
        "na": int(model.na),
        "nb": int(model.nb),
        "method": method.name,
        "classifier": model.classifier_.kind,
        "regressor": str(model.regressor),
        "method_options": options_to_json(method.options, "method_options"),
        "classifier_options": options_to_json(_classifier_options(model), "classifier_options"),
        "random_state": _saved_seed(model.random_state, "random_state"),
    }
    if model.output_limits is not None:  # written only when set: files without limits stay readable by
        params["output_limits"] = limits_to_json(model.output_limits)  # pwaopt versions before it
    if model.refinement != _OPTIONAL_PARAMS["refinement"]:
        params["refinement"] = str(model.refinement)
    if model.refinement_options:
        params["refinement_options"] = options_to_json(model.refinement_options, "refinement_options")
    if model.stable_margin is not None:
        params["stable_margin"] = float(model.stable_margin)
    seed = _classifier_seed(model)
    if seed is not None:
        params["classifier_random_state"] = seed
    fit = None
    if model.fit_ is not None:
        f = model.fit_
        fit = {
            "method": f.method,
            "cost": float_to_json(f.cost),
            "cost_history": [float_to_json(c) for c in f.cost_history],
            "n_iter": int(f.n_iter),
            "converged": bool(f.converged),
            "start_costs": [float_to_json(c) for c in f.start_costs],
            "seconds": float(f.seconds),
        }
        if not np.array_equal(f.theta, model.theta_):
            fit["theta"] = np.asarray(f.theta, dtype=float).tolist()
    from pwaopt import __version__

    doc: dict[str, Any] = {
        "format": FILE_FORMAT,
        "format_version": FORMAT_VERSION,
        "params": params,
        "n_u": int(model.n_u_),
        "theta": model.theta_.tolist(),
        "classifier": model.classifier_.to_dict(),
        "fit": fit,
        "labels": None if model.labels_ is None else [int(v) for v in model.labels_],
        "written_by": f"pwaopt {__version__}",
    }
    bound = getattr(model, "divergence_bound_", None)
    if bound is not None:
        doc["divergence_bound"] = float(bound)
    doc["sha256"] = checksum(doc)
    return doc


def smooth_to_dict(model: SmoothPWARX) -> dict[str, Any]:
    """The JSON document of :meth:`SmoothPWARX.save`: an envelope around the hard limit's PWARX document."""
    from pwaopt import __version__

    doc: dict[str, Any] = {
        "format": SMOOTH_FILE_FORMAT,
        "format_version": SMOOTH_FORMAT_VERSION,
        "temperature": float(model.temperature),
        "pwarx": model.to_pwarx().to_dict(),
        "written_by": f"pwaopt {__version__}",
    }
    doc["sha256"] = checksum(doc)
    return doc


def smooth_from_dict(cls: type[SmoothPWARX], doc: Any, temperature: float | None = None) -> SmoothPWARX:
    """A model of class ``cls`` from :func:`smooth_to_dict` output, or from a PWARX document and ``temperature``.

    ``temperature`` is required for a PWARX document and overrides the
    stored one of a SmoothPWARX document.
    """
    if isinstance(doc, dict) and doc.get("format") == FILE_FORMAT:
        if temperature is None:
            raise ModelFileError("this is a plain PWARX file: give SmoothPWARX.load(path, temperature=...)")
        return cls.from_pwarx(_CLASSES[FILE_FORMAT].from_dict(doc), temperature)
    _check_envelope(doc, SMOOTH_FILE_FORMAT)
    if sorted(doc) != sorted(_SMOOTH_KEYS):
        raise ModelFileError(f"a SmoothPWARX file must have exactly the entries {list(_SMOOTH_KEYS)}")
    verify_checksum(doc, "SmoothPWARX file")
    tau = doc["temperature"]
    if isinstance(tau, bool) or not isinstance(tau, numbers.Real) or not np.isfinite(tau) or tau <= 0:
        raise ModelFileError(f"'temperature' must be a positive number, got {tau!r}")
    hard = _CLASSES[FILE_FORMAT].from_dict(doc["pwarx"])
    return cls.from_pwarx(hard, float(tau) if temperature is None else temperature)


def model_to_dict(model: Any) -> dict[str, Any]:
    """The document of a fitted model of a class bound by :func:`model_class`, in its class's format."""
    encode = {FILE_FORMAT: pwarx_to_dict, SMOOTH_FILE_FORMAT: smooth_to_dict}[model.file_format]
    return encode(model)


def pwarx_from_dict(cls: type[PWARX], doc: Any) -> PWARX:
    """Rebuild a model of class ``cls`` from :func:`pwarx_to_dict` output (checks as :meth:`PWARX.load`)."""
    _check_envelope(doc, FILE_FORMAT)
    missing = [k for k in _TOP_KEYS if k not in doc]
    if missing:
        raise ModelFileError(f"PWARX model file lacks entries {missing}")
    unknown = sorted(set(doc) - set(_TOP_KEYS) - set(_OPTIONAL_TOP_KEYS))
    if unknown:
        raise ModelFileError(f"PWARX model file has unknown entries {unknown}")
    verify_checksum(doc, "PWARX model file")

    params = doc["params"]
    if not isinstance(params, dict):
        raise ModelFileError("'params' must be a JSON object")
    missing = [k for k in _PARAM_KEYS if k not in params and k not in _OPTIONAL_PARAMS]
    unknown = sorted(set(params) - set(_PARAM_KEYS))
    if missing or unknown:
        raise ModelFileError(f"'params' lacks {missing} / has unknown {unknown}")
    params = {**_OPTIONAL_PARAMS, **params}
    for key in ("method_options", "classifier_options"):
        if not isinstance(params[key], dict):
            raise ModelFileError(f"params[{key!r}] must be a JSON object")
        params[key] = params[key] or None  # written as {} for None, the parameters' default
    if params["refinement_options"] is not None and not isinstance(params["refinement_options"], dict):
        raise ModelFileError("params['refinement_options'] must be a JSON object or absent")
    rs = params["random_state"]
    if rs is not None and (isinstance(rs, bool) or not isinstance(rs, int)):
        raise ModelFileError(f"params['random_state'] must be an integer or null, got {rs!r}")
    limits = params["output_limits"]
    if limits is not None:
        if not isinstance(limits, list) or len(limits) != 2:
            raise ModelFileError(f"params['output_limits'] must be null or a [lo, hi] list, got {limits!r}")
        limits = tuple(limits)
    seed = params.pop("classifier_random_state")
    if seed is not None:
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ModelFileError(f"params['classifier_random_state'] must be a non-negative integer, got {seed!r}")
        try:  # the classifier object of the saved model, with its own seed and settings (see _classifier_options)
            params["classifier"] = _classifiers.get(params["classifier"], random_state=seed,
                                                    **(params["classifier_options"] or {}))
        except (TypeError, ValueError) as exc:
            raise ModelFileError(f"invalid classifier settings in the file: {exc}") from None
        params["classifier_options"] = None
    model = cls(**{**params, "output_limits": limits})
    try:
        model._check_params()
    except (TypeError, ValueError) as exc:
        raise ModelFileError(f"invalid PWARX parameters in the file: {exc}") from None
    n_u = doc["n_u"]
    if isinstance(n_u, bool) or not isinstance(n_u, int) or n_u < 1:
        raise ModelFileError(f"'n_u' must be a positive integer, got {n_u!r}")
    layout = regressor_layout(model.na, model.nb, n_u, model.regressor)
    theta = decode_matrix(doc["theta"], "theta", (model.n_models, layout.n_phi))
    clf = _classifiers.from_dict(doc["classifier"])
    if clf.kind != (model.classifier.kind if seed is not None else model.classifier):
        raise ModelFileError(
            f"the classifier is of kind {clf.kind!r} but params say {model.classifier!r}"
        )
    if clf.n_classes_ != model.n_models or clf.n_features_in_ != layout.n_classifier:
        raise ModelFileError(
            f"the classifier must have {model.n_models} classes and {layout.n_classifier} features, "
            f"got {clf.n_classes_} and {clf.n_features_in_}"
        )
    fit = _fit_from_json(doc["fit"], theta)
    labels = doc["labels"]
    if labels is not None:
        if not isinstance(labels, list) or not all(
            isinstance(v, int) and not isinstance(v, bool) and 0 <= v < model.n_models for v in labels
        ):
            raise ModelFileError(f"'labels' must be a list of mode indices in 0..{model.n_models - 1}")
        labels = np.asarray(labels, dtype=np.int64)
    bound = doc.get("divergence_bound")
    if bound is not None and (isinstance(bound, bool) or not isinstance(bound, numbers.Real)
                              or not np.isfinite(bound) or bound <= 0):
        raise ModelFileError(f"'divergence_bound' must be a positive number, got {bound!r}")
    model.theta_ = theta
    model.classifier_ = clf
    model.fit_ = fit
    model.labels_ = labels
    model.joint_ = None
    model.safe_margin_ = None
    model.divergence_bound_ = None if bound is None else float(bound)
    model.n_u_ = n_u
    model._record_structure()
    model.n_iter_ = 0 if fit is None else fit.n_iter
    return model


def _fit_from_json(f: Any, theta: np.ndarray) -> SwitchedFit | None:
    """The first-step summary ``fit`` of a model file (``None`` for ``null``)."""
    if f is None:
        return None
    if (not isinstance(f, dict) or any(k not in f for k in _FIT_KEYS)
            or any(k not in _FIT_KEYS + _OPTIONAL_FIT_KEYS for k in f)):
        raise ModelFileError(f"'fit' must be null or an object with the entries {list(_FIT_KEYS)} "
                             f"(and optionally {list(_OPTIONAL_FIT_KEYS)})")
    for key in ("cost_history", "start_costs"):
        if not isinstance(f[key], list):
            raise ModelFileError(f"fit[{key!r}] must be a list")
    n_iter = f["n_iter"]
    if isinstance(n_iter, bool) or not isinstance(n_iter, int) or n_iter < 0:
        raise ModelFileError(f"fit['n_iter'] must be a non-negative integer, got {n_iter!r}")
    if not isinstance(f["converged"], bool) or not isinstance(f["method"], str):
        raise ModelFileError("fit['converged'] must be a boolean and fit['method'] a string")
    first = theta.copy() if "theta" not in f else decode_matrix(f["theta"], "fit['theta']", theta.shape)
    return SwitchedFit(
        theta=first,
        cost=float_from_json(f["cost"], "cost"),
        cost_history=np.array([float_from_json(c, "cost_history") for c in f["cost_history"]]),
        n_iter=n_iter,
        converged=f["converged"],
        method=f["method"],
        start_costs=np.array([float_from_json(c, "start_costs") for c in f["start_costs"]]),
        seconds=float_from_json(f["seconds"], "seconds"),
    )
