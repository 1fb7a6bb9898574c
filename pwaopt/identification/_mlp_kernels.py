"""Numerical kernels of the multiple MLPs (section 2.6, Appendix A).

The forward pass of N sigmoid networks at once, the weighted loss (2.64)
and its gradient by weighted back-propagation ((A.27)-(A.29) with the output
local gradient weighted by (2.66) or (2.67), in the log domain of
:mod:`pwaopt.identification.weights`), the flat parameter layout, and the
per-sample update as one CasADi graph for sequential training.  Used by
:class:`pwaopt.identification.multiple_mlp.MultipleMLP`.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from pwaopt.identification.weights import (
    ABS_E_FLOOR,
    log_e2,
    logsumexp,
    normalized_log_weights,
)
from pwaopt.identification.weights import log_weights as _product_log_weights

__all__ = ["casadi_step", "forward", "log_weights", "pack", "safe_exp", "sigmoid", "unpack", "weighted_loss", "weighted_loss_grad"]

#: Product weights (2.66) are capped at ``exp(_LOG_W_CAP)`` = 1e300.
_LOG_W_CAP = math.log(1e300)
#: Largest argument of ``exp`` that does not overflow.
_LOG_MAX = math.log(np.finfo(np.float64).max)




def safe_exp(log_value: float) -> float:
    """``exp(log_value)``, returning ``inf`` instead of overflowing."""
    if log_value > _LOG_MAX:
        return math.inf
    return math.exp(log_value)


def sigmoid(v: np.ndarray) -> np.ndarray:
    """Sigmoid (A.1), ``1 / (1 + exp(-v))``, as ``(1 + tanh(v/2)) / 2`` (no overflow)."""
    return 0.5 + 0.5 * np.tanh(0.5 * v)


def log_weights(E: np.ndarray, weighting: str) -> np.ndarray:
    """Log of the squared weights of (2.66) or (2.67).

    Parameters
    ----------
    E : ndarray of shape (N, ...)
        Errors ``e_m = y - y_hat_m``, networks along axis 0.
    weighting : {"product", "normalized"}
        ``"product"`` gives ``log w_m^2 = sum_{j != m} log e_j^2`` (2.65),
        capped at ``log(1e300)``; ``"normalized"`` gives
        ``log(w_m^2 / sum_j w_j^2)`` (2.67) through ``logsumexp``.

    Returns
    -------
    ndarray, same shape as ``E``
    """
    L = log_e2(E)
    if weighting == "normalized":
        return normalized_log_weights(L)
    return np.minimum(_product_log_weights(L), _LOG_W_CAP)


def forward(
    weights: Sequence[np.ndarray], biases: Sequence[np.ndarray], X: np.ndarray
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Outputs of all N networks (A.3)-(A.8) and the hidden activations.

    ``weights[l]`` has shape ``(N, n_in, n_out)``, ``biases[l]`` ``(N, n_out)``;
    the last layer is linear with one output.  Returns ``(Y_hat, acts)`` with
    ``Y_hat`` of shape ``(N, n)`` and ``acts[l]`` of shape ``(N, n, n_l)``.
    """
    acts: list[np.ndarray] = []
    A: np.ndarray = X
    for W, b in zip(weights[:-1], biases[:-1]):
        A = sigmoid(np.matmul(A, W) + b[:, None, :])
        acts.append(A)
    out = np.matmul(A, weights[-1])[..., 0] + biases[-1]
    return out, acts


def weighted_loss(
    weights: Sequence[np.ndarray],
    biases: Sequence[np.ndarray],
    X: np.ndarray,
    y: np.ndarray,
    weighting: str,
) -> float:
    """Mean over samples of ``1/2 sum_m p_m^2 e_m^2`` (2.64), in the log domain."""
    E = y[None, :] - forward(weights, biases, X)[0]
    log_terms = log_weights(E, weighting) + log_e2(E)
    return safe_exp(math.log(0.5) + logsumexp(log_terms).item() - math.log(X.shape[0]))


def weighted_loss_grad(
    weights: Sequence[np.ndarray],
    biases: Sequence[np.ndarray],
    X: np.ndarray,
    y: np.ndarray,
    weighting: str,
    log_p2: np.ndarray | None = None,
) -> tuple[float, list[np.ndarray], list[np.ndarray], np.ndarray]:
    """Weighted loss and its gradient by weighted back-propagation.

    The loss is the mean over the ``n`` samples of
    ``1/2 sum_m p_m^2 e_m^2`` (2.64), where the weights ``p_m^2`` are held fixed
    (they are computed from the current errors unless ``log_p2`` is given), so
    the gradient is the back-propagation of Appendix A with the output local
    gradient (A.28) ``delta_m = p_m^2 e_m``, (2.66) or (2.67), and hidden local
    gradients (A.29).

    Returns
    -------
    loss : float
        The weighted loss (``inf`` if it overflows).
    grad_w, grad_b : lists of ndarray
        Gradients with respect to ``weights`` and ``biases``.
    log_p2 : ndarray of shape (N, n)
        The log weights used.
    """
    n = X.shape[0]
    out, acts = forward(weights, biases, X)
    E = y[None, :] - out
    if log_p2 is None:
        log_p2 = log_weights(E, weighting)
    log_terms = log_p2 + log_e2(E)
    loss = safe_exp(math.log(0.5) + logsumexp(log_terms).item() - math.log(n))
    delta = np.exp(log_p2) * E  # output local gradient (A.28)
    G = (-delta / n)[:, :, None]  # dLoss / d(output), shape (N, n, 1)
    n_layers = len(weights)
    grad_w: list[np.ndarray] = [np.empty(0)] * n_layers
    grad_b: list[np.ndarray] = [np.empty(0)] * n_layers
    for layer in range(n_layers - 1, -1, -1):
        A_prev = acts[layer - 1] if layer > 0 else X
        grad_w[layer] = np.matmul(np.swapaxes(A_prev, -1, -2), G)
        grad_b[layer] = G.sum(axis=1)
        if layer > 0:
            # hidden local gradient (A.29): back through W, times phi'(v)
            G = np.matmul(G, weights[layer].transpose(0, 2, 1)) * A_prev * (1.0 - A_prev)
    return loss, grad_w, grad_b, log_p2


def pack(weights: Sequence[np.ndarray], biases: Sequence[np.ndarray]) -> np.ndarray:
    """Flatten the parameters network by network, layer by layer (C order)."""
    n_networks = weights[0].shape[0]
    parts = []
    for m in range(n_networks):
        for W, b in zip(weights, biases):
            parts.append(W[m].ravel())
            parts.append(b[m].ravel())
    return np.concatenate(parts)


def unpack(
    theta: np.ndarray, sizes: Sequence[int], n_networks: int
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Inverse of :func:`pack`; ``sizes`` = (n_inputs, n_1, ..., 1)."""
    weights = [np.empty((n_networks, a, b)) for a, b in zip(sizes[:-1], sizes[1:])]
    biases = [np.empty((n_networks, b)) for b in sizes[1:]]
    k = 0
    for m in range(n_networks):
        for W, b in zip(weights, biases):
            size = W.shape[1] * W.shape[2]
            W[m] = theta[k : k + size].reshape(W.shape[1:])
            k += size
            b[m] = theta[k : k + b.shape[1]]
            k += b.shape[1]
    return weights, biases


def casadi_step(
    sizes: Sequence[int], n_networks: int, weighting: str, opts: dict | None = None
) -> Any:
    """CasADi function ``(theta, x, y, eta) -> theta_next``: one sequential update.

    The update is (A.27) for every layer of every network, with the output
    local gradient (A.28) weighted by (2.66) or (2.67) and the hidden local
    gradients (A.29), using the parameter layout of :func:`pack`.
    """
    import casadi as ca

    n_params = n_networks * sum(a * b + b for a, b in zip(sizes[:-1], sizes[1:]))
    theta = ca.SX.sym("theta", n_params)
    x = ca.SX.sym("x", sizes[0])
    y = ca.SX.sym("y")
    eta = ca.SX.sym("eta")

    nets = []
    k = 0
    for _ in range(n_networks):
        layers = []
        for a, b in zip(sizes[:-1], sizes[1:]):
            Wt = ca.reshape(theta[k : k + a * b], b, a)  # W^T, (n_out, n_in)
            k += a * b
            bias = theta[k : k + b]
            k += b
            layers.append((Wt, bias))
        inputs = [x]
        for Wt, bias in layers[:-1]:
            inputs.append(1.0 / (1.0 + ca.exp(-(ca.mtimes(Wt, inputs[-1]) + bias))))
        Wt, bias = layers[-1]
        out = ca.mtimes(Wt, inputs[-1]) + bias
        nets.append((layers, inputs, y - out))

    L = [2.0 * ca.log(ca.fmax(ca.fabs(e), ABS_E_FLOOR)) for _, _, e in nets]
    total = sum(L[1:], L[0])
    logw = [total - l_m for l_m in L]
    if weighting == "normalized":
        big = logw[0]
        for v in logw[1:]:
            big = ca.fmax(big, v)
        lse = big + ca.log(sum((ca.exp(v - big) for v in logw[1:]), ca.exp(logw[0] - big)))
        logw = [v - lse for v in logw]
    else:
        logw = [ca.fmin(v, _LOG_W_CAP) for v in logw]

    new = []
    for (layers, inputs, e), lw in zip(nets, logw):
        delta = ca.exp(lw) * e  # (A.28)
        updates = []
        for layer in range(len(layers) - 1, -1, -1):
            Wt, bias = layers[layer]
            a_in = inputs[layer]
            updates.append((Wt + eta * ca.mtimes(delta, a_in.T), bias + eta * delta))  # (A.27)
            if layer > 0:
                delta = ca.mtimes(Wt.T, delta) * a_in * (1.0 - a_in)  # (A.29)
        for Wt_new, b_new in reversed(updates):
            new.append(ca.vec(Wt_new))
            new.append(b_new)
    return ca.Function("wbp_step", [theta, x, y, eta], [ca.vertcat(*new)], opts or {})
