"""The JSON files of ``pwaopt transition``: a switched linear system in, its N^p models (5.39) out.

A **system file** describes the switched linear state-space system of
section 5.4.1, x(t+1) = A_s x(t) + B_s u(t), y(t) = C x(t) ((5.31)-(5.32)),
modes numbered from 0::

    {"A": [A_0, ..., A_{N-1}], "B": [B_0, ..., B_{N-1}], "C": C}

Each matrix is a list of rows (a number is a 1 x 1 matrix; a flat list is a
column for ``B`` and a row for ``C``); ``C`` may also be a list of N
matrices, one per mode.  With ``symbolic=True`` entries may be names such
as ``"a1"``, which become ``casadi.SX`` symbols.

A **models file** (``"format": "pwaopt.transition_models"``, version 1)
holds the models of :func:`~pwaopt.transition.linear.transition_models`::

    {"format": ..., "format_version": 1, "n_modes": N, "order": p,
     "n_inputs": q, "n_outputs": r, "symbolic": bool, "symbols": [names],
     "equation": "...", "models": [{"sequence": [...], "alpha": [p matrices],
     "beta": [p matrices]}, ...]}

``alpha[i]`` (r x r) and ``beta[i]`` (r x q) are the coefficients of
y(t+i) and u(t+i) in (5.39); symbolic coefficients are written as
expressions in text.  Since 2026-12-22 a file also carries the SHA-256
checksum of its canonical form (``"sha256"``, :func:`pwaopt.io.checksum`,
as the PWARX model files), verified when it is read; files written before
have none and are read without it.  :func:`read_transition_models` reads
numeric files back as :class:`~pwaopt.transition.model.TransitionModel`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from pwaopt.exceptions import DataError, ModelFileError
from pwaopt.io import checksum, decode_matrix, verify_checksum
from pwaopt.transition.model import TransitionModel

__all__ = [
    "FILE_FORMAT",
    "FORMAT_VERSION",
    "SwitchedSystem",
    "equation_text",
    "read_switched_system",
    "read_transition_models",
    "switched_system_from_dict",
    "transition_models_from_dict",
    "transition_models_json",
    "transition_models_to_dict",
    "write_transition_models",
]

#: The ``format`` of a models file.
FILE_FORMAT = "pwaopt.transition_models"
#: The ``format_version`` written (and the only one read).
FORMAT_VERSION = 1
#: The model equation, as written in every models file.
EQUATION = "y(t+p) = sum_i alpha[i] y(t+i) + sum_i beta[i] u(t+i), i = 0..p-1 (5.39)"


@dataclass(frozen=True)
class SwitchedSystem:
    """The matrices of a system file, ready for :func:`~pwaopt.transition.linear.transition_models`.

    Attributes
    ----------
    A : list of N matrices (p, p)
        ``numpy`` arrays, or ``casadi.SX`` where an entry is a name.
    B : list of N matrices (p, q)
    C : matrix (r, p), or list of N matrices (one output matrix per mode)
    symbols : dict of str to casadi.SX
        The names found in the file, each one symbol (empty for a numeric system).
    """

    A: list[Any]
    B: list[Any]
    C: Any
    symbols: dict[str, Any] = field(default_factory=dict)

    @property
    def n_modes(self) -> int:
        """Number N of modes."""
        return len(self.A)

    @property
    def symbolic(self) -> bool:
        """Whether any entry is a name (then the models are derived symbolically)."""
        return bool(self.symbols)


def _names(v: Any) -> Iterator[str]:
    if isinstance(v, str):
        yield v
    elif isinstance(v, list):
        for x in v:
            yield from _names(x)


def _check_entries(v: Any, where: str, symbolic: bool) -> None:
    if isinstance(v, list):
        for x in v:
            _check_entries(x, where, symbolic)
    elif isinstance(v, bool) or not isinstance(v, (int, float, str)):
        raise DataError(f"{where} must hold numbers{' or names' if symbolic else ''}, found {v!r}")


def _matrix(value: Any, where: str, symbols: dict[str, Any], symbolic: bool, role: str) -> Any:
    """A numpy array, or a casadi.SX when it holds names (with ``symbolic``); new names join ``symbols``."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [[value]]
    if not isinstance(value, list) or not value:
        raise DataError(f"{where} must be a non-empty matrix (a list of rows), got {value!r}")
    _check_entries(value, where, symbolic)
    rows = value if isinstance(value[0], list) else ([value] if role == "C" else [[v] for v in value])
    if any(not isinstance(r, list) for r in rows) or len({len(r) for r in rows}) != 1:
        raise DataError(f"{where} is not a rectangular matrix (rows of equal length)")
    first = next(_names(rows), None)
    if first is None:
        return np.array(rows, dtype=float)
    if not symbolic:
        raise DataError(f"{where} holds names ({first!r}): add --symbolic (symbolic=True) for symbolic coefficients")
    out = ca.SX(len(rows), len(rows[0]))
    for i, r in enumerate(rows):
        for j, v in enumerate(r):
            if isinstance(v, str):
                name = v.strip()
                if not name.isidentifier():
                    raise DataError(f"{where}: {v!r} is not a valid symbol name")
                symbols.setdefault(name, ca.SX.sym(name))
                out[i, j] = symbols[name]
            else:
                out[i, j] = float(v)
    return out


def switched_system_from_dict(doc: Mapping[str, Any], *, symbolic: bool = False, where: str = "") -> SwitchedSystem:
    """The :class:`SwitchedSystem` of a parsed system file (see the module docstring).

    Parameters
    ----------
    doc : mapping
        With keys ``"A"``, ``"B"``, ``"C"``.
    symbolic : bool, default False
        Allow names as entries (``casadi.SX`` symbols).
    where : str
        Prefix of error messages (e.g. the file's path).

    Raises
    ------
    DataError
        On a missing key, an empty or ragged matrix, a count of ``B``
        matrices other than that of ``A``, an entry that is neither a number
        nor (with ``symbolic``) a valid name.
    """
    pre = f"{where}: " if where else ""
    for key in ("A", "B", "C"):
        if key not in doc:
            raise DataError(f"{pre}the system needs the key {key!r}")
    for key in ("A", "B"):
        if not isinstance(doc[key], list) or not doc[key]:
            raise DataError(f"{pre}{key!r} must be a list of one matrix per mode")
    if len(doc["A"]) != len(doc["B"]):
        raise DataError(f"{pre}'A' has {len(doc['A'])} matrices but 'B' has {len(doc['B'])} (one per mode)")
    symbols: dict[str, Any] = {}
    As = [_matrix(a, f"{pre}A[{i}]", symbols, symbolic, "A") for i, a in enumerate(doc["A"])]
    Bs = [_matrix(b, f"{pre}B[{i}]", symbols, symbolic, "B") for i, b in enumerate(doc["B"])]
    C_raw = doc["C"]
    per_mode = (isinstance(C_raw, list) and C_raw and isinstance(C_raw[0], list) and C_raw[0]
                and isinstance(C_raw[0][0], list))
    if per_mode:
        C: Any = [_matrix(c, f"{pre}C[{i}]", symbols, symbolic, "C") for i, c in enumerate(C_raw)]
    else:
        C = _matrix(C_raw, f"{pre}C", symbols, symbolic, "C")
    return SwitchedSystem(A=As, B=Bs, C=C, symbols=symbols)


def read_switched_system(path: str | os.PathLike[str], *, symbolic: bool = False) -> SwitchedSystem:
    """Read a system file (see the module docstring); messages start with its path.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    DataError
        If it is not strict JSON (:func:`pwaopt.io.read_json`) or not a
        system (see :func:`switched_system_from_dict`).
    """
    from pwaopt.io import read_json

    doc = read_json(path, what="switched system description", keys=("A", "B", "C"))
    return switched_system_from_dict(doc, symbolic=symbolic, where=str(path))


def _simplified(c: Any) -> Any:
    return ca.simplify(ca.SX(c))


def _coefficient_text(c: Any, symbolic: bool) -> str:
    """One coefficient matrix as text: ``-0.7``, ``[1, 2; 3, 4]`` or expressions."""
    if symbolic:
        c = _simplified(c)
        if c.shape == (1, 1):
            return str(c[0, 0])
        return "[" + "; ".join(", ".join(str(c[i, j]) for j in range(c.shape[1])) for i in range(c.shape[0])) + "]"
    a = np.asarray(c, dtype=float)
    if a.size == 1:
        return f"{float(a.ravel()[0]):.6g}"
    return "[" + "; ".join(", ".join(f"{v:.6g}" for v in row) for row in a) + "]"


def equation_text(model: TransitionModel) -> str:
    """The model (5.39) as one equation, e.g. ``y(t+2) = (-0.7) y(t+1) + (-0.9) y(t) + (0.2) u(t+1) + (0.3) u(t)``."""
    p, symbolic = model.order, model.is_symbolic
    terms = [f"({_coefficient_text(model.alpha[i], symbolic)}) y(t+{i})" for i in reversed(range(p))]
    terms += [f"({_coefficient_text(model.beta[i], symbolic)}) u(t+{i})" for i in reversed(range(p))]
    return f"y(t+{p}) = " + " + ".join(terms).replace("y(t+0)", "y(t)").replace("u(t+0)", "u(t)")


def _coefficient_json(c: Any, symbolic: bool) -> list[list[Any]]:
    if symbolic:
        c = _simplified(c)
        return [[str(c[i, j]) for j in range(c.shape[1])] for i in range(c.shape[0])]
    return np.asarray(c, dtype=float).tolist()


def transition_models_to_dict(models: Mapping[tuple[int, ...], TransitionModel], *, n_modes: int,
                              symbols: Sequence[str] = ()) -> dict[str, Any]:
    """The models file's document of ``models`` (see the module docstring).

    Parameters
    ----------
    models : mapping of switching sequence to TransitionModel
        As returned by :func:`~pwaopt.transition.linear.transition_models`.
    n_modes : int
        Number N of modes of the system.
    symbols : sequence of str
        Names of the symbols of a symbolic system (written sorted).

    Raises
    ------
    DataError
        If ``models`` is empty.
    """
    if not models:
        raise DataError("models must hold at least one transition model")
    first = next(iter(models.values()))
    symbolic = first.is_symbolic
    doc = {
        "format": FILE_FORMAT,
        "format_version": FORMAT_VERSION,
        "n_modes": int(n_modes),
        "order": first.order,
        "n_inputs": first.n_inputs,
        "n_outputs": first.n_outputs,
        "symbolic": symbolic,
        "symbols": sorted(symbols),
        "equation": EQUATION,
        "models": [
            {"sequence": list(seq), "alpha": [_coefficient_json(a, symbolic) for a in tm.alpha],
             "beta": [_coefficient_json(b, symbolic) for b in tm.beta]}
            for seq, tm in models.items()
        ],
    }
    doc["sha256"] = checksum(doc)
    return doc


def transition_models_json(models: Mapping[tuple[int, ...], TransitionModel], *, n_modes: int,
                           symbols: Sequence[str] = ()) -> str:
    """The text of a models file: :func:`transition_models_to_dict` as indented JSON, newline-terminated."""
    return json.dumps(transition_models_to_dict(models, n_modes=n_modes, symbols=symbols), indent=1) + "\n"


def write_transition_models(path: str | os.PathLike[str], models: Mapping[tuple[int, ...], TransitionModel], *,
                            n_modes: int, symbols: Sequence[str] = ()) -> Path:
    """Write a models file through :func:`pwaopt.output.write_text` (checked, atomic); returns its path."""
    from pwaopt.output import write_text

    return write_text(path, transition_models_json(models, n_modes=n_modes, symbols=symbols),
                      label="transition models file")


def transition_models_from_dict(doc: Mapping[str, Any], *, where: str = "") -> dict[tuple[int, ...], TransitionModel]:
    """The numeric models of a parsed models file, keyed by switching sequence.

    Raises
    ------
    ModelFileError
        If ``doc`` is not a models file of :data:`FORMAT_VERSION`, is
        symbolic (its expressions are text, not read back), its header's
        ``n_modes``, ``order``, ``n_inputs`` or ``n_outputs`` is not a
        positive integer, or a model is malformed or disagrees with the
        header (sizes, a mode ``>= n_modes``) or with the first model's
        sequence length.
    """
    pre = f"{where}: " if where else ""
    if not isinstance(doc, Mapping) or doc.get("format") != FILE_FORMAT:
        raise ModelFileError(f"{pre}not a transition models file (no \"format\": \"{FILE_FORMAT}\")")
    version = doc.get("format_version")
    if isinstance(version, bool) or version != FORMAT_VERSION:
        raise ModelFileError(f"{pre}format_version {doc.get('format_version')!r} is not supported "
                             f"(this pwaopt reads version {FORMAT_VERSION})")
    if doc.get("symbolic"):
        raise ModelFileError(f"{pre}symbolic coefficients are stored as text and are not read back: derive them "
                             "again with transition_models(..., symbolic=True)")
    unknown = sorted(set(doc) - set(_KEYS))
    if unknown:
        raise ModelFileError(f"{pre}unknown entries {unknown}; a models file has {list(_KEYS)}")
    if "sha256" in doc:
        try:
            verify_checksum(doc, "transition models file")
        except ModelFileError as exc:
            raise ModelFileError(f"{pre}{exc}") from None
    entries = doc.get("models")
    if not isinstance(entries, list) or not entries:
        raise ModelFileError(f"{pre}'models' must be a non-empty list")
    header = _header(doc, pre)
    length = 0  # of every sequence: the first model's (p, or p + 1 with per-mode C, module linear)
    out: dict[tuple[int, ...], TransitionModel] = {}
    for k, entry in enumerate(entries):
        try:
            # numbers only (no text, no booleans); the sizes are checked against the header below
            alpha = [decode_matrix(a, f"models[{k}].alpha[{i}]", np.shape(a)) for i, a in enumerate(entry["alpha"])]
            beta = [decode_matrix(b, f"models[{k}].beta[{i}]", np.shape(b)) for i, b in enumerate(entry["beta"])]
            sequence = entry["sequence"]
            if not isinstance(sequence, list) or not all(
                    isinstance(m, int) and not isinstance(m, bool) for m in sequence):
                raise TypeError(f"'sequence' must be a list of integer modes, got {sequence!r}")
            tm = TransitionModel(tuple(sequence), alpha, beta)
        except ModelFileError as exc:
            raise ModelFileError(f"{pre}{exc}") from None
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelFileError(f"{pre}models[{k}] is malformed: {exc}") from None
        length = length or len(tm.sequence)
        _check_against_header(tm, header, length, f"{pre}models[{k}]")
        if tm.sequence in out:
            raise ModelFileError(f"{pre}models[{k}] repeats the sequence {list(tm.sequence)}")
        out[tm.sequence] = tm
    return out


#: The header keys of a models file that every model must agree with.
_HEADER_KEYS = ("n_modes", "order", "n_inputs", "n_outputs")
#: Every entry a models file may have.
_KEYS = ("format", "format_version", *_HEADER_KEYS, "symbolic", "symbols", "equation", "models", "sha256")


def _header(doc: Mapping[str, Any], pre: str) -> dict[str, int]:
    """The header's sizes (positive ints), or a ModelFileError naming the first bad one."""
    sizes = {}
    for key in _HEADER_KEYS:
        value = doc.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ModelFileError(f"{pre}{key!r} must be a positive integer, got {value!r}")
        sizes[key] = value
    return sizes


def _check_against_header(tm: TransitionModel, header: Mapping[str, int], length: int, where: str) -> None:
    """A ModelFileError if ``tm``'s sizes or modes disagree with the file's header, or its sequence is not ``length`` long."""
    for key in ("order", "n_inputs", "n_outputs"):
        if getattr(tm, key) != header[key]:
            raise ModelFileError(f"{where} has {key} {getattr(tm, key)} but the file's {key!r} is {header[key]}")
    if len(tm.sequence) != length:
        raise ModelFileError(f"{where}: its sequence {list(tm.sequence)} must have {length} modes, as the first "
                             f"model's (order {header['order']}, plus one with per-mode output matrices)")
    if max(tm.sequence) >= header["n_modes"]:
        raise ModelFileError(f"{where}: its sequence {list(tm.sequence)} names a mode beyond the file's "
                             f"n_modes {header['n_modes']} (modes are numbered from 0)")


def read_transition_models(path: str | os.PathLike[str]) -> dict[tuple[int, ...], TransitionModel]:
    """Read a numeric models file written by :func:`write_transition_models` (or ``pwaopt transition``).

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ModelFileError
        If it is not strict JSON or not a numeric models file (see
        :func:`transition_models_from_dict`).
    """
    from pwaopt.io import read_json

    doc = read_json(path, what="transition models file", error=ModelFileError)
    return transition_models_from_dict(doc, where=str(path))
