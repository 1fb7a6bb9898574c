"""PWARX models with smooth (softmax) gating, differentiable in all their parameters.

A hard PWARX model (3.1)-(3.3) selects one affine submodel by the argmax of
the classifier's scores ``s(.)`` (section 3.4), so its free-run simulation is
piecewise constant in the partition parameters and cannot be refined by
gradients.  :class:`SmoothPWARX` replaces the argmax by a softmax at a
temperature ``tau > 0``::

    w(t) = softmax(s(c(t)) / tau)                  c(t) = x~(t) or x(t)   (3.9)-(3.10)
    y(t+1) = sum_m w_m(t) phi(t)^T theta_m          phi(t) = [x(t); 1]     (3.3)

with the same scores ``s`` as the hard model's classifier (affine for the
``"logistic"`` and ``"linear-svm"`` kinds, the logits of the MLP, or the RBF
expansion of the SVM).  As ``tau -> 0`` the weights tend to the indicator of
``argmax s``, so the smooth model tends to the hard one wherever the largest
score is unique (away from the region boundaries); :meth:`SmoothPWARX.to_pwarx`
returns that hard limit and :meth:`SmoothPWARX.from_pwarx` the smoothing of a
hard model.

The model is also a CasADi graph in an explicit parameter vector ``p``
(:meth:`SmoothPWARX.parameters`): the submodel parameters theta and the gate
parameters (the score layer ``W, b``; for an MLP also its hidden layers; the
standardisation ``mean, scale`` and an SVM's support vectors stay fixed).  The
one-step predictor (:meth:`SmoothPWARX.step_function`) and the free-run
simulator (:meth:`SmoothPWARX.simulator`, built with ``Function.mapaccum``) are
differentiable in ``p`` and in the initial outputs, which is what
:func:`pwaopt.pwarx.refine.refine` optimises.

File format (choice; read and written by the codec :mod:`pwaopt.pwarx.model_file`,
so :func:`pwaopt.load_model` reads it too): :meth:`SmoothPWARX.save` writes a JSON envelope
``{"format": "pwaopt.SmoothPWARX", "format_version": 1, "temperature": tau,
"pwarx": <the unchanged po.PWARX document of to_pwarx(), with its own
checksum>, "written_by", "sha256"}``.  The embedded document is exactly what
:meth:`pwaopt.PWARX.save` writes, so the hard model can always be recovered
(``SmoothPWARX.load(path).to_pwarx()``), and :meth:`SmoothPWARX.load` also reads
a plain ``po.PWARX`` file (then the temperature must be given).  To hand the
model to code that only knows :class:`pwaopt.PWARX`, save ``to_pwarx()``.
"""

from __future__ import annotations

import logging
import numbers
from collections.abc import Callable, Mapping
from typing import Any

import casadi as ca
import numpy as np

from pwaopt import classifiers as _classifiers
from pwaopt._validation import as_array, as_signal, check_limits, check_real
from pwaopt.classifiers.base import EMPTY_SCORE, Classifier
from pwaopt.classifiers.mlp import _act_casadi
from pwaopt.exceptions import DataError
from pwaopt.identification import Method
from pwaopt.pwarx.base import PWARXModelBase, check_divergence_bound
from pwaopt.pwarx.estimator import PWARX
from pwaopt.pwarx.kernels import (
    check_free_run,
    check_theta,
    partition_from_parts,
    saturate,
)
from pwaopt.pwarx.layout import regressor_layout
from pwaopt.pwarx.model_file import (
    SMOOTH_FILE_FORMAT,
    SMOOTH_FORMAT_VERSION,
    json_seed,
    model_class,
    read_model,
    smooth_from_dict,
)
from pwaopt.regressors import add_constant

__all__ = ["SMOOTH_FILE_FORMAT", "SMOOTH_FORMAT_VERSION", "SmoothPWARX", "softmax_weights"]

logger = logging.getLogger(__name__)


def softmax_weights(scores: Any, temperature: float) -> np.ndarray:
    """Mode weights ``softmax(scores / temperature)`` along the last axis.

    Computed stably (the row maximum is subtracted first), so any positive
    temperature, however small, gives finite weights; ties share the weight.

    Parameters
    ----------
    scores : array_like of shape (..., N)
    temperature : float
        ``tau > 0``.

    Returns
    -------
    ndarray of the shape of ``scores``, rows summing to one.
    """
    tau = check_real(temperature, "temperature", minimum=0.0, strict=True)
    raw = np.asarray(scores, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        s = raw / tau
        s = s - s.max(axis=-1, keepdims=True)
        if np.isnan(s).any():  # scores / tau beyond the float range (a tiny tau): the differences first
            s = (raw - raw.max(axis=-1, keepdims=True)) / tau
    e = np.exp(s)
    return e / e.sum(axis=-1, keepdims=True)


def _softmax_casadi(s: Any, tau: float) -> Any:
    z = s / tau
    z = z - ca.mmax(z)
    e = ca.exp(z)
    return e / ca.sum1(e)


# --------------------------------------------------------------------- gate parameters
def _gate_blocks(clf: Classifier) -> list[tuple[str, tuple[int, int] | tuple[int]]]:
    """Names and shapes of the gate's free parameter blocks, in packing order."""
    blocks: list[tuple[str, Any]] = []
    if clf.kind == "mlp":
        for i, (W, b) in enumerate(zip(clf.hidden_weights_, clf.hidden_biases_)):
            blocks.append((f"hidden_weights[{i}]", W.shape))
            blocks.append((f"hidden_biases[{i}]", b.shape))
    blocks.append(("score_weights", clf.score_weights_.shape))
    blocks.append(("score_bias", clf.score_bias_.shape))
    return blocks


def _gate_values(clf: Classifier) -> list[np.ndarray]:
    vals: list[np.ndarray] = []
    if clf.kind == "mlp":
        for W, b in zip(clf.hidden_weights_, clf.hidden_biases_):
            vals += [np.asarray(W, float), np.asarray(b, float)]
    vals += [np.asarray(clf.score_weights_, float), np.asarray(clf.score_bias_, float)]
    return vals


def _pack(arrays: list[np.ndarray]) -> np.ndarray:
    # column-major, to match casadi.reshape
    return np.concatenate([np.asarray(a, float).ravel(order="F") for a in arrays]) if arrays else np.zeros(0)


def _unpack_blocks(p: np.ndarray, shapes: list[Any]) -> list[np.ndarray]:
    out, k = [], 0
    for shape in shapes:
        n = int(np.prod(shape))
        out.append(np.array(p[k : k + n]).reshape(shape, order="F"))
        k += n
    return out


def _casadi_blocks(p: Any, shapes: list[Any]) -> list[Any]:
    out, k = [], 0
    for shape in shapes:
        n = int(np.prod(shape))
        rows, cols = (shape[0], shape[1]) if len(shape) == 2 else (shape[0], 1)
        out.append(ca.reshape(p[k : k + n], rows, cols))
        k += n
    return out


def _classifier_with(clf: Classifier, values: list[np.ndarray]) -> Classifier:
    """A copy of ``clf`` (through its dictionary form) with new gate parameter values.

    The score layer is re-centred over the trained modes (which changes
    neither the softmax nor the argmax) and the modes without training
    samples keep their zero weights and :data:`EMPTY_SCORE`, as the
    classifier conventions require.
    """
    d = clf.to_dict()
    vals = list(values)
    if clf.kind == "mlp":
        n_layers = len(clf.hidden_weights_)
        d["hidden_weights"] = [vals[2 * i].tolist() for i in range(n_layers)]
        d["hidden_biases"] = [vals[2 * i + 1].tolist() for i in range(n_layers)]
    W = np.array(vals[-2], dtype=float)
    b = np.array(vals[-1], dtype=float)
    present = np.asarray(clf.present_classes_, dtype=np.int64)
    empty = np.setdiff1d(np.arange(clf.n_classes_), present)
    if present.size:
        W[:, present] -= W[:, present].mean(axis=1, keepdims=True)
        b[present] -= b[present].mean()
    W[:, empty] = 0.0
    b[empty] = EMPTY_SCORE
    d["score_weights"] = W.tolist()
    d["score_bias"] = b.tolist()
    return _classifiers.from_dict(d)


def _check_pwarx_params(params: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """A copy of ``pwarx_params``, whose keys must be parameters of :class:`~pwaopt.PWARX`."""
    if params is None:
        return None
    if not isinstance(params, Mapping):
        raise TypeError(f"pwarx_params must be a mapping of PWARX parameters or None, got {type(params).__name__}")
    unknown = sorted(set(params) - set(PWARX._get_param_names()))
    if unknown:
        raise ValueError(f"pwarx_params has keys that are not PWARX parameters: {unknown}")
    return dict(params)


# --------------------------------------------------------------------- the model
@model_class(SMOOTH_FILE_FORMAT)
class SmoothPWARX(PWARXModelBase):
    """PWARX model with softmax gating at temperature ``tau`` (see the module docstring).

    Build it from a fitted hard model with :meth:`from_pwarx` (or from parts
    with the constructor); it has the hard model's conventions: orders
    ``na``, ``nb`` counting terms, ``x(t) = [y(t..t-na+1), u(t..t-nb+1)]``,
    one-step :meth:`predict` and free-run :meth:`simulate` with
    ``y_init`` holding the first ``max(na, nb)`` outputs.

    Parameters
    ----------
    theta : array_like of shape (N, na + nb * n_u + 1)
        Submodel parameters; row ``m`` gives ``phi(t)^T theta[m]``.
    classifier : Classifier
        A fitted classifier with N classes on the classifier input (x~ or x);
        its scores are the gate's logits.
    na, nb : int
        Orders of x(t).
    regressor : {"standard", "modified"}, default "standard"
        Classifier input x(t) (Classifier I) or x~(t) (Classifier II), as
        :class:`~pwaopt.pwarx.PWARX`'s default ("modified" until 2026-12-22).
    temperature : float, default 1.0
        Softmax temperature ``tau > 0``; ``tau -> 0`` gives the hard model.
    n_u : int, default 1
        Number of inputs.
    method : str or Method, default "lhm"
        Recorded for :meth:`to_pwarx` (the first-step method of a refit).
    random_state : int or None
        Recorded for :meth:`to_pwarx`.
    output_limits : (lo, hi), optional
        Output saturation, as :class:`pwaopt.PWARX`: the mixture is clipped,
        ``y(t+1) = min(hi, max(lo, sum_m w_m phi^T theta_m))``.
    divergence_bound : float, optional
        ``|y|`` beyond which a free run counts as diverged, as
        :attr:`pwaopt.PWARX.divergence_bound_` (:meth:`from_pwarx` copies it).
    pwarx_params : mapping, optional
        The ``get_params()`` of the hard model it came from (:meth:`from_pwarx`
        records them), given back by :meth:`to_pwarx`, so that a clone of the
        hard limit refits with that model's pipeline (refinement, options,
        margin); kept in the model file with the hard limit's document.

    Attributes
    ----------
    theta_ : ndarray of shape (N, n_phi)
    classifier_ : Classifier
    divergence_bound_ : float or None
    n_models, na, nb, n_u_, regressor, temperature
    """

    def __init__(
        self,
        theta: Any,
        classifier: Classifier,
        na: int,
        nb: int,
        regressor: str = "standard",
        *,
        temperature: float = 1.0,
        n_u: int = 1,
        method: str | Method = "lhm",
        random_state: Any = None,
        output_limits: tuple[float | None, float | None] | None = None,
        divergence_bound: float | None = None,
        pwarx_params: Mapping[str, Any] | None = None,
    ) -> None:
        layout = regressor_layout(na, nb, n_u, regressor)
        th = check_theta(theta, layout)
        self.temperature = check_real(temperature, "temperature", minimum=0.0, strict=True)
        if not isinstance(classifier, Classifier):
            raise TypeError(f"classifier must be a fitted pwaopt Classifier, got {type(classifier).__name__}")
        self.classifier_ = partition_from_parts(classifier, th.shape[0], layout)
        self.theta_ = th
        self.n_models = int(th.shape[0])
        self.na = layout.na
        self.nb = layout.nb
        self.n_u_ = layout.n_u
        self.regressor = layout.regressor
        self._record_structure()
        self.method = method
        self.random_state = json_seed(random_state)  # only an int seed has a JSON form
        limits = check_limits(output_limits, "output_limits")
        self.output_limits = None if output_limits is None else limits
        self.divergence_bound_ = check_divergence_bound(divergence_bound)
        self.pwarx_params = _check_pwarx_params(pwarx_params)

    def __repr__(self) -> str:
        return (
            f"SmoothPWARX(n_models={self.n_models}, na={self.na}, nb={self.nb}, "
            f"regressor={self.regressor!r}, classifier={self.classifier_.kind!r}, "
            f"temperature={self.temperature:g}"
            + ("" if self.output_limits is None else f", output_limits={self.output_limits}")
            + ")"
        )

    # ------------------------------------------------------------ conversions
    @classmethod
    def from_pwarx(cls, model: PWARX, temperature: float = 1.0) -> SmoothPWARX:
        """The softmax-gated version of a fitted hard :class:`~pwaopt.PWARX`.

        Parameters
        ----------
        model : PWARX
            A fitted model (``fit``, ``load`` or ``from_parts``).
        temperature : float, default 1.0
            ``tau > 0``.  For an MLP classifier ``tau = 1`` gives the
            network's own class probabilities as weights.

        Raises
        ------
        TypeError
            If ``model`` is not a PWARX.
        NotFittedError
            If it is not fitted.
        """
        if not isinstance(model, PWARX):
            raise TypeError(f"model must be a pwaopt.PWARX, got {type(model).__name__}")
        model._check_fitted()
        return cls(
            model.theta_.copy(),
            _classifiers.from_dict(model.classifier_.to_dict()),
            model.na,
            model.nb,
            model.regressor,
            temperature=temperature,
            n_u=model.n_u_,
            method=model.method,
            random_state=model.random_state,
            output_limits=model.output_limits,
            divergence_bound=model.divergence_bound_,
            pwarx_params=model.get_params(deep=False),
        )

    def to_pwarx(self) -> PWARX:
        """The hard limit ``tau -> 0``: a :class:`~pwaopt.PWARX` with the same theta and scores.

        Returns
        -------
        PWARX
            Built with :meth:`PWARX.from_parts` (``fit_`` and ``labels_`` are
            None), with the settings of the hard model it came from
            (``pwarx_params``) where they are known.
        """
        hard = PWARX.from_parts(
            self.theta_.copy(),
            _classifiers.from_dict(self.classifier_.to_dict()),
            self.na,
            self.nb,
            self.regressor,
            n_u=self.n_u_,
            method=self.method,
            random_state=self.random_state,
            output_limits=self.output_limits,
            divergence_bound=self.divergence_bound_,
        )
        return hard.set_params(**self.pwarx_params) if self.pwarx_params else hard

    def with_temperature(self, temperature: float) -> SmoothPWARX:
        """A copy at another temperature."""
        return self.with_parameters(self.parameters(), temperature=temperature)

    # ------------------------------------------------------------ parameters
    @property
    def parameter_blocks(self) -> list[tuple[str, tuple[int, ...]]]:
        """Names and shapes of the blocks of :meth:`parameters`, in order (``theta`` first)."""
        return [("theta", self.theta_.shape)] + _gate_blocks(self.classifier_)

    @property
    def n_parameters(self) -> int:
        """Length of :meth:`parameters`."""
        return int(sum(int(np.prod(s)) for _, s in self.parameter_blocks))

    @property
    def n_theta(self) -> int:
        """Number of submodel parameters, the first entries of :meth:`parameters`."""
        return int(self.theta_.size)

    def parameters(self) -> np.ndarray:
        """The parameter vector ``p`` of the CasADi graphs.

        ``p = [theta (row by row); gate blocks]`` where the gate blocks are,
        for an MLP, every hidden layer's weights and biases, then (all kinds)
        the score layer ``W`` (n_phi, N) and ``b`` (N,), matrices stacked
        column by column (:attr:`parameter_blocks` lists them).

        Returns
        -------
        ndarray of shape (n_parameters,)
            A new array.
        """
        return np.concatenate([self.theta_.ravel(), _pack(_gate_values(self.classifier_))])

    def with_parameters(self, p: Any, *, temperature: float | None = None) -> SmoothPWARX:
        """A new model with parameter vector ``p`` (layout of :meth:`parameters`).

        The score layer is re-centred and the modes without training samples
        keep their constant :data:`~pwaopt.classifiers.EMPTY_SCORE`, so the
        new classifier follows the conventions of :mod:`pwaopt.classifiers`.

        Raises
        ------
        DataError
            If ``p`` has the wrong length or holds NaN/inf.
        """
        p = as_array(p, "p", ndim=1)
        if p.size != self.n_parameters:
            raise DataError(f"p must have {self.n_parameters} entries (n_parameters), got {p.size}")
        theta = p[: self.n_theta].reshape(self.theta_.shape)
        shapes = [s for _, s in _gate_blocks(self.classifier_)]
        clf = _classifier_with(self.classifier_, _unpack_blocks(p[self.n_theta :], shapes))
        return SmoothPWARX(
            theta, clf, self.na, self.nb, self.regressor,
            temperature=self.temperature if temperature is None else temperature,
            n_u=self.n_u_, method=self.method, random_state=self.random_state,
            output_limits=self.output_limits, divergence_bound=self.divergence_bound_,
            pwarx_params=self.pwarx_params,
        )

    # ------------------------------------------------------------ numpy evaluation
    def weights(self, X: Any) -> np.ndarray:
        """Mode weights ``softmax(s(c) / tau)`` of standard regressor rows.

        Parameters
        ----------
        X : array_like of shape (n, n_x)
            Standard regressors x(t).

        Returns
        -------
        ndarray of shape (n, N), rows summing to one.
        """
        X = self._check_x(X)
        s = self.classifier_.scores(X[:, self.regressor_layout.classifier_index])
        return softmax_weights(s, self.temperature)

    def predict_from_regressors(self, X: Any) -> np.ndarray:
        """One-step predictions ``sum_m w_m phi^T theta_m`` of standard regressor rows (numpy)."""
        X = self._check_x(X)
        W = self.weights(X)
        return saturate(np.einsum("ij,ij->i", W, add_constant(X) @ self.theta_.T), self.limits)

    def _gate(self) -> Callable[[np.ndarray, np.ndarray], float]:
        """The softmax mixture: ``y(t+1) = sum_m w_m phi(t)^T theta_m``, ``w = softmax(s / tau)``, saturated."""
        theta_x, theta_c = self.theta_[:, :-1], self.theta_[:, -1]
        tau = self.temperature
        lo, hi = self.limits

        def softmax_mixture(s: np.ndarray, x: np.ndarray) -> float:
            s = s / tau
            e = np.exp(s - s.max())
            return min(hi, max(lo, float((e @ (theta_x @ x + theta_c)) / e.sum())))

        return softmax_mixture

    # ------------------------------------------------------------ CasADi graphs
    def _gate_scores(self, c: Any, p_gate: Any) -> Any:
        """Scores of classifier input ``c`` (column) with gate parameters ``p_gate``."""
        clf = self.classifier_
        z = (c - ca.DM(clf.mean_)) / ca.DM(clf.scale_)
        blocks = _casadi_blocks(p_gate, [s for _, s in _gate_blocks(clf)])
        if clf.kind == "mlp":
            h = z
            for i in range(len(clf.hidden_weights_)):
                h = _act_casadi(clf.activation_, ca.mtimes(blocks[2 * i].T, h) + blocks[2 * i + 1])
        elif clf.score_weights_.shape[0] == 0:
            return blocks[-1]
        else:
            h = clf._features_casadi(z)
        return ca.mtimes(blocks[-2].T, h) + blocks[-1]

    def _predict_expr(self, x: Any, p: Any) -> tuple[Any, Any]:
        layout = self.regressor_layout
        idx = [int(i) for i in layout.classifier_index]
        c = x if len(idx) == layout.n_x else ca.vertcat(*[x[i] for i in idx])
        s = self._gate_scores(c, p[self.n_theta :])
        w = _softmax_casadi(s, self.temperature)
        theta_t = ca.reshape(p[: self.n_theta], layout.n_phi, self.n_models)  # column m = theta_m
        preds = ca.mtimes(theta_t.T, ca.vertcat(x, 1))
        return saturate(ca.dot(w, preds), self.limits), w

    def to_casadi(self, symbol: str = "SX") -> ca.Function:
        """The one-step predictor ``casadi.Function('smooth_pwarx', [x], [y_next, w])``.

        Parameters
        ----------
        symbol : {"SX", "MX"}, default "SX"

        Returns
        -------
        casadi.Function
            Input the standard regressor ``x`` (n_x, 1); outputs ``y_next``
            and the mode weights ``w`` (N, 1), with this model's parameters
            as constants.
        """
        if symbol not in ("SX", "MX"):
            raise ValueError(f"symbol must be 'SX' or 'MX', got {symbol!r}")
        sym = ca.SX if symbol == "SX" else ca.MX
        x = sym.sym("x", self.regressor_layout.n_x)
        y_next, w = self._predict_expr(x, ca.DM(self.parameters()))
        return ca.Function("smooth_pwarx", [x], [y_next, w], ["x"], ["y_next", "w"])

    def step_function(self) -> ca.Function:
        """One free-run step in the parameters: ``Function('step', [state, u_lags, p], [state_next, y_next])``.

        ``state = [y(t), ..., y(t-na+1)]`` (one dummy entry when ``na = 0``),
        ``u_lags = [u(t); ...; u(t-nb+1)]`` (``nb * n_u`` entries, one dummy
        when ``nb = 0``), ``p`` the vector of :meth:`parameters`; ``y_next``
        is y(t+1) and ``state_next`` the state at t+1.  SX graph, for
        ``mapaccum``.
        """
        na, nb, n_u = self.na, self.nb, self.n_u_
        ns, nu = max(na, 1), max(nb * n_u, 1)
        state = ca.SX.sym("state", ns)
        ul = ca.SX.sym("u_lags", nu)
        p = ca.SX.sym("p", self.n_parameters)
        parts = []
        if na:
            parts.append(state)
        if nb:
            parts.append(ul)
        x = ca.vertcat(*parts)
        y_next, _ = self._predict_expr(x, p)
        if na > 1:
            state_next = ca.vertcat(y_next, *[state[i] for i in range(na - 1)])
        else:
            state_next = y_next if na else state
        return ca.Function("step", [state, ul, p], [state_next, y_next],
                           ["state", "u_lags", "p"], ["state_next", "y_next"])

    def u_lag_matrix(self, u: Any, start: int | None = None, stop: int | None = None) -> np.ndarray:
        """Columns ``[u(t); ...; u(t-nb+1)]`` for the steps t = start .. stop-1 of a free run.

        Defaults: ``start = max(na, nb) - 1`` (the first simulated step) and
        ``stop = T - 1``.  Shape (max(nb * n_u, 1), stop - start).
        """
        U = as_signal(u, "u")
        self._check_u(U)
        T, nb = U.shape[0], self.nb
        start = self.n_start - 1 if start is None else int(start)
        stop = T - 1 if stop is None else int(stop)
        if start < max(nb - 1, 0) or stop > T or stop < start:
            raise DataError(f"steps {start}..{stop - 1} are outside the record of {T} samples")
        if nb == 0:
            return np.zeros((1, stop - start))
        cols = [U[t - nb + 1 : t + 1][::-1].ravel() for t in range(start, stop)]
        return np.array(cols, dtype=float).T.reshape(nb * self.n_u_, stop - start)

    def simulator(self, n_steps: int) -> ca.Function:
        """Free run of ``n_steps`` steps as ``Function('simulate', [state0, U, p], [Y])``.

        Built with ``step_function().mapaccum``, so it is differentiable in
        the initial state, the parameters and the inputs.

        Parameters
        ----------
        n_steps : int
            Number of steps (outputs produced).

        Returns
        -------
        casadi.Function
            ``state0`` the regressor's output part at the first step,
            ``[y(t0), ..., y(t0-na+1)]``; ``U`` the matrix of
            :meth:`u_lag_matrix` (one column per step); ``p`` the
            parameters; ``Y`` (1, n_steps) the outputs y(t0+1), ...
        """
        if isinstance(n_steps, bool) or not isinstance(n_steps, numbers.Integral) or n_steps < 1:
            raise ValueError(f"n_steps must be a positive integer, got {n_steps!r}")
        return self.step_function().mapaccum("simulate", int(n_steps))

    def initial_state(self, y_init: Any) -> np.ndarray:
        """The simulator's ``state0`` from ``y_init`` (the first ``max(na, nb)`` outputs)."""
        y0 = as_array(y_init, "y_init", ndim=(0, 1)).reshape(-1)
        if y0.size != self.n_start:
            raise DataError(f"y_init must hold {self.n_start} outputs, got {y0.size}")
        return y0[::-1][: self.na].copy() if self.na else np.zeros(1)

    def simulate_casadi(self, u: Any, y_init: Any) -> np.ndarray:
        """Free-run simulation through :meth:`simulator` (the CasADi twin of :meth:`simulate`)."""
        U, y0 = check_free_run(self, u, y_init)
        T, n0 = U.shape[0], self.n_start
        y = np.full(T, np.nan)
        y[:n0] = y0
        if T > n0:
            F = self.simulator(T - n0)
            out = F(self.initial_state(y0), self.u_lag_matrix(U), self.parameters())
            y[n0:] = np.asarray(out[1]).ravel()
        return y

    # ------------------------------------------------------------ persistence
    @classmethod
    def load(cls, path: Any, temperature: float | None = None) -> SmoothPWARX:
        """Read a file of :meth:`save`, or a plain :meth:`pwaopt.PWARX.save` file.

        Parameters
        ----------
        path : path-like
        temperature : float, optional
            Required for a plain PWARX file; for a SmoothPWARX file it
            overrides the stored temperature.

        Raises
        ------
        FileNotFoundError
            If the file does not exist.
        ModelFileError
            On malformed JSON, unknown format or version, a checksum mismatch
            (of the envelope or of the embedded PWARX document), or a plain
            PWARX file without ``temperature``; the message names the file.
        """
        return read_model(path, lambda doc: cls.from_dict(doc, temperature=temperature))

    @classmethod
    def from_dict(cls, doc: Any, temperature: float | None = None) -> SmoothPWARX:
        """Rebuild a model from :meth:`to_dict` output or a PWARX document (see :meth:`load`)."""
        return smooth_from_dict(cls, doc, temperature)
