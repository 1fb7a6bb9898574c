"""Input-output transition models of switched linear systems (thesis Chapter 5).

A switched linear system (5.31)-(5.32)

.. math::

    \\xi(t+1) = A_{\\sigma(t)} \\xi(t) + B_{\\sigma(t)} u(t), \\qquad
    y(t) = C \\xi(t),

with ``N`` subsystems of order ``p``, ``q`` inputs and ``r`` outputs, is
described exactly by ``N**p`` input-output models (Theorem 5.1), one for every
switching sequence ``(sigma(t), ..., sigma(t+p-1))``:

.. math::

    y(t+p) = \\sum_{i=0}^{p-1} \\alpha_i\\, y(t+i) + \\sum_{i=0}^{p-1} \\beta_i\\, u(t+i)
    \\qquad (5.39)

The models at switching instants are the *transition models*. They are derived
here as in section 5.4.1: the state is recovered from ``p`` outputs through a
left inverse of the sequence's observability matrix (5.33), (5.37) and
substituted into (5.36).

Conventions
-----------
* Modes are numbered from 0 (the thesis numbers them from 1). The key of a
  model is the tuple ``(sigma(t), ..., sigma(t+p-1))``; the thesis's transition
  model (5.24) "switching from subsystem 1 to subsystem 2" is the key ``(0, 1)``.
* For ``r > 1`` the ``p``-step observability matrix is ``(p*r) x p`` and not
  square. The Moore-Penrose left inverse ``O^+ = (O^T O)^{-1} O^T`` of (5.38) is
  used (computed through the SVD for numeric data). Any left inverse gives a
  model that is exact on the system's outputs, because the stacked, input-
  corrected outputs lie in the range of ``O``; the Moore-Penrose one is the
  minimum-norm choice of the coefficients and is the one the thesis writes.
* One output matrix per subsystem (``y(t) = C_{sigma(t)} xi(t)``) is an
  extension beyond the thesis, which assumes a common ``C``: then ``y(t+p)``
  depends on ``sigma(t+p)`` as well, and the keys have ``p + 1`` entries
  ``(sigma(t), ..., sigma(t+p))`` (``N**(p+1)`` models).

The same derivation code runs on CasADi ``DM`` (numeric coefficients) and
``SX`` (symbolic coefficients, ``symbolic=True``), see
:func:`symbolic_observable_canonical` for the symbolic system (5.20).
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from pwaopt._validation import as_array, check_int, check_limit, check_real
from pwaopt.exceptions import DataError, RankWarning, UnobservableError
from pwaopt.limits import MAX_SEQUENCES
from pwaopt.transition.model import Matrix, TransitionModel, is_casadi

__all__ = [
    "DEFAULT_TOL",
    "ILL_CONDITIONED",
    "observability_matrix",
    "parse_system",
    "symbolic_observable_canonical",
    "transition_models",
]

#: Default relative tolerance of the rank test of Assumption 5.1.
DEFAULT_TOL = 1e-10
#: Above the rank test but below this smallest/largest singular value ratio, a sequence's
#: observability matrix is ill-conditioned: its model is derived with a RankWarning (the
#: coefficients' relative errors grow like machine epsilon / ratio, here beyond about 1e-8).
ILL_CONDITIONED = 1e-8


# ---------------------------------------------------------------------------
# Input conversion and checks
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _System:
    """Checked switched system, matrices as casadi DM (numeric) or SX."""

    As: list
    Bs: list
    Cs: list  # one entry (shared C) or N entries (one per subsystem)
    per_mode_output: bool
    symbolic: bool

    @property
    def n_modes(self) -> int:
        return len(self.As)

    @property
    def n_states(self) -> int:
        return int(self.As[0].shape[0])

    @property
    def n_inputs(self) -> int:
        return int(self.Bs[0].shape[1])

    @property
    def n_outputs(self) -> int:
        return int(self.Cs[0].shape[0])

    def C_at(self, seq: Sequence[int], k: int) -> Any:
        """Output matrix at time t+k of a switching sequence."""
        return self.Cs[seq[k]] if self.per_mode_output else self.Cs[0]


def _is_statespace(obj: Any) -> bool:
    return (
        not isinstance(obj, np.ndarray)
        and not is_casadi(obj)
        and all(hasattr(obj, k) for k in ("A", "B", "C"))
    )


def _as_matrix(value: Any, name: str, role: str) -> Matrix:
    """One matrix: an SX stays SX, anything else becomes a 2-D float array.

    ``role`` is ``"A"``, ``"B"`` (a 1-D value is a column) or ``"C"`` (a 1-D
    value is a row).
    """
    if isinstance(value, ca.MX):
        raise TypeError(f"{name} must be numeric or casadi.SX, got casadi.MX")
    if isinstance(value, ca.SX):
        return value
    if isinstance(value, ca.DM):
        value = np.array(value)
    arr = as_array(value, name, ndim=(1, 2) if role != "A" else 2)
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1) if role == "B" else arr.reshape(1, -1)
    return arr


def _as_matrix_list(value: Any, name: str, role: str) -> list:
    """A sequence of N matrices (list/tuple or a 3-D array)."""
    if isinstance(value, (ca.SX, ca.DM, ca.MX)):
        raise DataError(
            f"{name} must be a sequence of N matrices (one per subsystem), got a single "
            f"casadi matrix of shape {value.shape}; wrap it in a list"
        )
    if isinstance(value, np.ndarray):
        if value.ndim != 3 and not (role == "B" and value.ndim == 2):
            raise DataError(
                f"{name} must be a sequence of N matrices (a list or a 3-D array), "
                f"got an array of shape {value.shape}; wrap a single matrix in a list"
            )
        items = list(value)
    elif isinstance(value, (list, tuple)):
        items = list(value)
        if role == "A" and items and not any(is_casadi(v) or np.ndim(v) == 2 for v in items):
            raise DataError(
                f"{name} must be a sequence of N square matrices, got something of shape "
                f"{np.shape(value)}; wrap a single matrix in a list"
            )
    else:
        raise TypeError(f"{name} must be a list of matrices, got {type(value).__name__}")
    if not items:
        raise DataError(f"{name} must hold at least one matrix, got none")
    return [_as_matrix(v, f"{name}[{i}]", role) for i, v in enumerate(items)]


def _is_per_mode_C(C: Any) -> bool:
    """A list/tuple of matrices or a 3-D array means one C per subsystem."""
    if isinstance(C, np.ndarray):
        return C.ndim == 3
    if isinstance(C, (list, tuple)):
        if any(is_casadi(c) for c in C):
            return True
        try:
            return np.ndim(np.asarray(C, dtype=float)) == 3
        except (TypeError, ValueError):
            return True  # ragged: a list of differently shaped matrices
    return False


def _to_casadi(m: Matrix, name: str, symbolic: bool) -> Any:
    if isinstance(m, ca.SX):
        if symbolic:
            return m
        if not m.is_constant():
            raise TypeError(
                f"{name} holds casadi symbols {ca.symvar(m)}; pass symbolic=True "
                f"to derive symbolic coefficients"
            )
        return ca.evalf(m)
    return ca.SX(m) if symbolic else ca.DM(m)


def parse_system(As: Any, Bs: Any, C: Any, symbolic: bool) -> _System:
    """Check and convert ``As``, ``Bs``, ``C`` (or a list of state-space objects)."""
    if isinstance(As, (list, tuple)) and As and all(_is_statespace(s) for s in As):
        if Bs is not None:
            raise TypeError("Bs must be None when As is a list of state-space systems")
        systems = list(As)
        for i, s in enumerate(systems):
            dt = getattr(s, "dt", None)
            if dt is not None and not isinstance(dt, bool) and dt == 0:
                raise DataError(f"As[{i}] is a continuous-time system; (5.31) needs discrete time")
            D = getattr(s, "D", None)
            if D is not None and np.any(np.asarray(D, dtype=float) != 0):
                raise DataError(f"As[{i}] has a nonzero D matrix; (5.32) has no feedthrough")
        As = [np.asarray(s.A, dtype=float) for s in systems]
        Bs = [np.asarray(s.B, dtype=float) for s in systems]
        if C is None:
            Cs_all = [np.asarray(s.C, dtype=float) for s in systems]
            if not all(c.shape == Cs_all[0].shape and np.array_equal(c, Cs_all[0]) for c in Cs_all):
                raise DataError(
                    "the systems have different C matrices, but (5.32) assumes a common C; "
                    "pass C=[C_0, ..., C_{N-1}] explicitly for one output matrix per subsystem"
                )
            C = Cs_all[0]
    if Bs is None or C is None:
        raise TypeError("Bs and C are required unless As is a list of state-space systems")

    A_list = _as_matrix_list(As, "As", "A")
    B_list = _as_matrix_list(Bs, "Bs", "B")
    per_mode = _is_per_mode_C(C)
    C_list = _as_matrix_list(C, "C", "C") if per_mode else [_as_matrix(C, "C", "C")]

    N = len(A_list)
    n = int(A_list[0].shape[0])
    for i, A in enumerate(A_list):
        if tuple(A.shape) != (n, n):
            shapes = [tuple(a.shape) for a in A_list]
            raise DataError(
                f"As must hold square matrices of one size ({n}, {n}); As[{i}] has shape "
                f"{tuple(A.shape)} (shapes: {shapes})"
            )
    if n < 1:
        raise DataError("As must hold matrices of order p >= 1, got shape (0, 0)")
    if len(B_list) != N:
        raise DataError(f"Bs must hold N={N} matrices (one per entry of As), got {len(B_list)}")
    q = int(B_list[0].shape[1])
    for i, B in enumerate(B_list):
        if int(B.shape[0]) != n:
            raise DataError(
                f"Bs[{i}] must have p={n} rows to match As, got shape {tuple(B.shape)}"
            )
        if int(B.shape[1]) != q:
            raise DataError(
                f"Bs must all have q={q} columns (from Bs[0]); Bs[{i}] has shape {tuple(B.shape)}"
            )
    if per_mode and len(C_list) != N:
        raise DataError(f"C must hold N={N} matrices when given per subsystem, got {len(C_list)}")
    r = int(C_list[0].shape[0])
    for i, Cm in enumerate(C_list):
        nm = f"C[{i}]" if per_mode else "C"
        if tuple(Cm.shape) != (r, n) or r < 1:
            raise DataError(
                f"{nm} must have shape ({max(r, 1)}, {n}) (r outputs x p={n} states), "
                f"got {tuple(Cm.shape)}"
            )
    if q < 1:
        raise DataError(f"Bs must have at least one column, got shape {tuple(B_list[0].shape)}")

    sym = bool(symbolic)
    return _System(
        As=[_to_casadi(A, f"As[{i}]", sym) for i, A in enumerate(A_list)],
        Bs=[_to_casadi(B, f"Bs[{i}]", sym) for i, B in enumerate(B_list)],
        Cs=[_to_casadi(Cm, "C", sym) for Cm in C_list],
        per_mode_output=per_mode,
        symbolic=sym,
    )


# ---------------------------------------------------------------------------
# Derivation, one code path for DM and SX
# ---------------------------------------------------------------------------


def _products(sys: _System, seq: Sequence[int]) -> list:
    """``Phi_k = A_{s[k-1]} ... A_{s[0]}`` for k = 0..p (Phi_0 = I)."""
    eye = ca.SX.eye(sys.n_states) if sys.symbolic else ca.DM.eye(sys.n_states)
    phis = [eye]
    for k in range(sys.n_states):
        phis.append(ca.mtimes(sys.As[seq[k]], phis[-1]))
    return phis


def _observability(sys: _System, seq: Sequence[int], phis: list) -> Any:
    """The p-step observability matrix (5.33) of a switching sequence."""
    p = sys.n_states
    return ca.vertcat(*[ca.mtimes(sys.C_at(seq, k), phis[k]) for k in range(p)])


def _markov(sys: _System, seq: Sequence[int], k: int, j: int) -> Any:
    """Effect ``C_{s[k]} A_{s[k-1]} ... A_{s[j+1]} B_{s[j]}`` of u(t+j) on y(t+k), j < k."""
    M = sys.Bs[seq[j]]
    for m in range(j + 1, k):
        M = ca.mtimes(sys.As[seq[m]], M)
    return ca.mtimes(sys.C_at(seq, k), M)


def _left_inverse(O: Any) -> Any:
    """Left inverse of a full-column-rank observability matrix, (5.6) / (5.38).

    Square: the inverse. Tall: the Moore-Penrose left inverse
    ``(O^T O)^{-1} O^T``; for numeric data through the SVD (``numpy.linalg.pinv``)
    for accuracy, which is the same matrix.
    """
    square = O.shape[0] == O.shape[1]
    if isinstance(O, ca.DM):
        Onp = np.array(O)
        return ca.DM(np.linalg.inv(Onp) if square else np.linalg.pinv(Onp))
    if square:
        return ca.inv(O)
    Ot = O.T
    return ca.solve(ca.mtimes(Ot, O), Ot)


def _check_observable(sys: _System, seq: tuple[int, ...], O: Any, tol: float) -> None:
    """Assumption 5.1: the observability matrix has full column rank p."""
    p = sys.n_states
    if isinstance(O, ca.DM):
        points = [np.array(O)]
    else:
        syms = ca.symvar(O)
        if not syms:
            points = [np.array(ca.evalf(O))]
        else:
            f = ca.Function("O", [ca.vertcat(*syms)], [O])
            rng = np.random.default_rng(12345)
            points = [np.array(f(rng.standard_normal(len(syms)))) for _ in range(3)]
    ok = False
    smin_rel = 0.0
    for Onp in points:
        s = np.linalg.svd(Onp, compute_uv=False)
        rel = float(s[p - 1] / s[0]) if s.size >= p and s[0] > 0 else 0.0
        smin_rel = max(smin_rel, rel)
        ok = ok or rel > tol
    where = " (at random values of its symbols)" if not isinstance(O, ca.DM) else ""
    if not ok:
        raise UnobservableError(
            f"switching sequence {seq} violates uniform observability (Assumption 5.1): its "
            f"{O.shape[0]} x {p} observability matrix (5.33) is rank deficient or too ill-conditioned for "
            f"rank {p}{where}; smallest/largest singular value = {smin_rel:.3g} <= tol = {tol:g}"
        )
    if smin_rel < ILL_CONDITIONED:
        warnings.warn(
            f"switching sequence {seq}: its observability matrix (5.33) is ill-conditioned{where} "
            f"(smallest/largest singular value {smin_rel:.3g}): its transition model's coefficients may "
            f"be large and carry relative errors of about {np.finfo(float).eps / smin_rel:.1g}",
            RankWarning, stacklevel=4,
        )


def _check_all_observable(sys: _System, length: int, tol: float) -> None:
    """Assumption 5.1 for every switching sequence of ``length``, before any model is derived.

    The observability matrix (5.33) depends on the first p - 1 modes (p with
    one C per subsystem): each such prefix is checked once, with the rest of
    the sequence at mode 0, so the first violating sequence in the models'
    lexicographic order is the one named.
    """
    n_prefix = sys.n_states if sys.per_mode_output else sys.n_states - 1
    for prefix in itertools.product(range(sys.n_modes), repeat=max(n_prefix, 0)):
        seq = prefix + (0,) * (length - len(prefix))
        _check_observable(sys, seq, _observability(sys, seq, _products(sys, seq)), tol)


def _derive(sys: _System, seq: tuple[int, ...]) -> TransitionModel:
    """The input-output model (5.39) of one switching sequence."""
    p, r = sys.n_states, sys.n_outputs
    phis = _products(sys, seq)
    O = _observability(sys, seq, phis)  # observable: checked by _check_all_observable
    # y(t+p) = C A_{s[p-1]}...A_{s[0]} xi(t) + sum_j G[p][j] u(t+j)       (5.36)
    # xi(t) = O^+ (Y - sum_j G[.][j] u(t+j))                             (5.37)
    K = ca.mtimes(ca.mtimes(sys.C_at(seq, p), phis[p]), _left_inverse(O))  # r x (p r)
    alpha = [K[:, i * r : (i + 1) * r] for i in range(p)]
    beta = []
    for j in range(p):
        b = _markov(sys, seq, p, j)
        for k in range(j + 1, p):
            b = b - ca.mtimes(alpha[k], _markov(sys, seq, k, j))
        beta.append(b)
    if sys.symbolic:
        alpha = [ca.simplify(a) for a in alpha]
        beta = [ca.simplify(b) for b in beta]
    else:
        alpha = [np.array(a, dtype=float) for a in alpha]
        beta = [np.array(b, dtype=float) for b in beta]
    return TransitionModel(tuple(seq), alpha, beta)


def transition_models(
    As: Any,
    Bs: Any = None,
    C: Any = None,
    *,
    symbolic: bool = False,
    tol: float = DEFAULT_TOL,
    max_sequences: int = MAX_SEQUENCES,
) -> dict[tuple[int, ...], TransitionModel]:
    """All ``N**p`` input-output models (5.39) of a switched linear system.

    Parameters
    ----------
    As : sequence of N arrays (p, p), or of casadi.SX, or of state-space systems
        Subsystem matrices ``A_i`` of (5.31), modes numbered from 0 (a list or a
        3-D array). A list of python-control ``StateSpace`` (discrete-time,
        ``D = 0``) or any objects with attributes ``A``, ``B``, ``C`` may be
        given instead, with ``Bs`` omitted.
    Bs : sequence of N arrays (p, q), optional
        Input matrices ``B_i`` (a 1-D entry of length p is a column).
    C : array (r, p), or sequence of N arrays (r, p), optional
        Output matrix of (5.32). A list of matrices (or a 3-D array) means one
        output matrix per subsystem, ``y(t) = C_{sigma(t)} xi(t)``; then the keys
        have p + 1 entries (see the module notes). A 1-D C is a row.
    symbolic : bool, default False
        Return the coefficients as ``casadi.SX`` expressions in the symbols of
        the input matrices (numeric entries become constants). Inputs holding
        casadi symbols need ``symbolic=True``.
    tol : float, default 1e-10
        A sequence whose observability matrix (5.33) has
        ``sigma_min / sigma_max <= tol`` violates Assumption 5.1; one above it
        but below :data:`ILL_CONDITIONED` (1e-8) is derived with a
        :class:`~pwaopt.exceptions.RankWarning`. Every sequence is checked
        before any model is derived. Symbolic matrices are tested at random
        values of their symbols (generic rank).
    max_sequences : int, default MAX_SEQUENCES (10**5)
        Largest number of models derived; ``N**p`` (``N**(p+1)`` with one C
        per subsystem) above it is refused before any is derived.

    Returns
    -------
    dict
        ``{(sigma(t), ..., sigma(t+p-1)): TransitionModel}`` with ``N**p``
        entries in lexicographic order (Theorem 5.1, (5.40)).

    Raises
    ------
    SizeLimitError
        If ``N**p`` exceeds ``max_sequences``.
    DataError
        If the shapes of ``As``, ``Bs`` and ``C`` do not fit together.
    UnobservableError
        If a switching sequence violates the uniform observability condition
        (Assumption 5.1); the message names the sequence.
    TypeError
        If an argument is of the wrong kind (e.g. casadi.MX, or symbols with
        ``symbolic=False``).

    Examples
    --------
    The system (5.71)-(5.72) gives the transition model (5.75) for the key
    ``(0, 1)`` (subsystem 1 then 2 in the thesis's numbering):

    >>> As = [[[-0.5, 1], [-0.9, 0]], [[-0.7, 1], [-0.3, 0]]]
    >>> Bs = [[0.8, 0.3], [0.2, 0.4]]
    >>> tm = transition_models([np.array(a) for a in As], Bs, [1, 0])
    >>> np.round([tm[(0, 1)].alpha[1][0, 0], tm[(0, 1)].alpha[0][0, 0]], 12)
    array([-0.7, -0.9])
    """
    if not isinstance(symbolic, bool):
        raise TypeError(f"symbolic must be a bool, got {type(symbolic).__name__}")
    tol = check_real(tol, "tol", minimum=0.0)
    max_sequences = check_int(max_sequences, "max_sequences", minimum=1)
    sys = parse_system(As, Bs, C, symbolic)
    length = sys.n_states + (1 if sys.per_mode_output else 0)
    check_limit(sys.n_modes**length, max_sequences,
                f"{sys.n_modes} modes and switching sequences of length {length} give {sys.n_modes}**{length} "
                "transition models", "max_sequences (pwaopt transition --max-sequences)")
    _check_all_observable(sys, length, tol)
    return {seq: _derive(sys, seq) for seq in itertools.product(range(sys.n_modes), repeat=length)}


def observability_matrix(As: Any, C: Any, sequence: Sequence[int]) -> np.ndarray:
    """The p-step observability matrix (5.33) of one switching sequence.

    Parameters
    ----------
    As : sequence of N arrays (p, p)
        Subsystem matrices.
    C : array (r, p) or sequence of N arrays (r, p)
        Output matrix (shared or one per subsystem).
    sequence : sequence of int
        ``(sigma(t), ..., sigma(t+p-2))`` or longer; entries beyond ``p - 1``
        are ignored.

    Returns
    -------
    numpy.ndarray, shape (p*r, p)
        ``[C; C A_{sigma(t)}; ...; C A_{sigma(t+p-2)} ... A_{sigma(t)}]``.
    """
    A_list = _as_matrix_list(As, "As", "A")
    n = int(A_list[0].shape[0])
    Bs = [np.zeros((n, 1)) for _ in A_list]
    sys = parse_system(A_list, Bs, C, False)
    seq = tuple(check_int(s, "sequence entry", minimum=0) for s in sequence)
    need = n if sys.per_mode_output else max(n - 1, 0)  # C_{sigma(t+p-1)} is in the last block row
    if len(seq) < need or any(s >= sys.n_modes for s in seq):
        what = "p" if sys.per_mode_output else "p-1"
        raise DataError(
            f"sequence must hold at least {what}={need} modes in 0..{sys.n_modes - 1}"
            f"{' (one C per subsystem)' if sys.per_mode_output else ''}, got {seq}"
        )
    seq = seq + (0,) * (n + 1 - len(seq))
    return np.array(_observability(sys, seq, _products(sys, seq)), dtype=float)


# ---------------------------------------------------------------------------
# Symbolic system of (5.20)
# ---------------------------------------------------------------------------


def symbolic_observable_canonical(
    n_modes: int = 2, order: int = 2
) -> tuple[list, list, Any, dict[str, Any]]:
    """Symbolic SISO subsystems in observable canonical form, as in (5.20)-(5.21).

    Mode ``i`` (numbered from 0) has

    .. math::

        A_i = \\begin{bmatrix} -a_{i+1,1} & 1 & & \\\\ \\vdots & & \\ddots & \\\\
              -a_{i+1,p-1} & & & 1 \\\\ -a_{i+1,p} & 0 & \\cdots & 0 \\end{bmatrix},
        \\quad B_i = [b_{i+1,1}, \\dots, b_{i+1,p}]^T, \\quad C = [1, 0, \\dots, 0].

    Parameters
    ----------
    n_modes : int, default 2
        Number N of subsystems.
    order : int, default 2
        Order p.

    Returns
    -------
    As, Bs : lists of casadi.SX
        ``A_i`` (p x p) and ``B_i`` (p x 1).
    C : casadi.SX, (1, p)
        The common output matrix.
    symbols : dict
        Name -> ``casadi.SX`` symbol. Names follow the thesis's numbering,
        ``"a11"`` is :math:`a_{11}` of mode 0 (with an underscore, ``"a1_10"``,
        when an index exceeds 9).
    """
    N = check_int(n_modes, "n_modes", minimum=1)
    p = check_int(order, "order", minimum=1)
    sep = "_" if max(N, p) > 9 else ""
    symbols: dict[str, Any] = {}
    As, Bs = [], []
    for i in range(N):
        A = ca.SX.zeros(p, p)
        B = ca.SX.zeros(p, 1)
        for j in range(p):
            a = ca.SX.sym(f"a{i + 1}{sep}{j + 1}")
            b = ca.SX.sym(f"b{i + 1}{sep}{j + 1}")
            symbols[a.name()] = a
            symbols[b.name()] = b
            A[j, 0] = -a
            if j + 1 < p:
                A[j, j + 1] = 1
            B[j, 0] = b
        As.append(A)
        Bs.append(B)
    C = ca.SX.zeros(1, p)
    C[0, 0] = 1
    return As, Bs, C, symbols
