"""Training loops of the multiple MLPs (section 2.6, Appendix A): batch, sequential, early stopping.

:func:`train_batch` takes one gradient step of the weighted loss (2.64) per
epoch; :func:`train_sequential` folds the per-sample update (A.27)-(A.29)
(:func:`sequential_step`, optionally JIT-compiled) over each shuffled epoch;
:class:`Monitor` keeps the best weights on held-out training samples and says
when to stop.  Used by :class:`pwaopt.identification.multiple_mlp.MultipleMLP`.
"""

from __future__ import annotations

import logging
import math
import os
import tempfile
import warnings
from typing import Any

import numpy as np

from pwaopt.identification._mlp_kernels import (
    casadi_step,
    pack,
    unpack,
    weighted_loss,
    weighted_loss_grad,
)

__all__ = ["Monitor", "sequential_step", "train_batch", "train_sequential"]

logger = logging.getLogger("pwaopt.identification.multiple_mlp")


class Monitor:
    """Early stopping on held-out training samples (inactive when ``val`` is None).

    After every epoch :meth:`stop` evaluates the weighted loss (2.64) on the
    held-out samples, remembers the weights of its best value, and asks to
    stop once ``patience`` epochs have passed without the loss falling below
    ``(1 - tol)`` times the best.  :meth:`final` returns the best weights (the
    last ones when inactive).
    """

    def __init__(
        self, val: tuple[np.ndarray, np.ndarray] | None, weighting: str, patience: int, tol: float
    ) -> None:
        self.val, self.weighting, self.patience, self.tol = val, weighting, patience, tol
        self.curve: list[float] = []
        self.best_loss = math.inf
        self.best_epoch = 0
        self.best_params: tuple[list[np.ndarray], list[np.ndarray]] | None = None
        self._since_reset = 0
        self._reset_level = math.inf

    def stop(self, weights: list[np.ndarray], biases: list[np.ndarray], epoch: int) -> bool:
        if self.val is None:
            return False
        loss = weighted_loss(weights, biases, self.val[0], self.val[1], self.weighting)
        self.curve.append(loss)
        if loss < self.best_loss:
            self.best_loss, self.best_epoch = loss, epoch
            self.best_params = ([W.copy() for W in weights], [b.copy() for b in biases])
        if loss < (1.0 - self.tol) * self._reset_level:
            self._reset_level = loss
            self._since_reset = 0
        else:
            self._since_reset += 1
        return self._since_reset >= self.patience

    def final(
        self, weights: list[np.ndarray], biases: list[np.ndarray]
    ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        if self.best_params is None:
            return weights, biases
        return self.best_params


def train_batch(
    weights: list[np.ndarray],
    biases: list[np.ndarray],
    Xs: np.ndarray,
    ys: np.ndarray,
    rates: np.ndarray,
    weighting: str,
    monitor: Monitor,
) -> tuple[list[np.ndarray], list[np.ndarray], list[float], bool]:
    """Full-batch gradient descent on the mean weighted loss (2.64) at the learning rates ``rates``.

    Returns the kept weights and biases (``monitor.final``), the loss of every
    epoch, and whether the run diverged (a non-finite loss or parameter).
    """
    losses: list[float] = []
    log_every = max(1, len(rates) // 10)
    with np.errstate(over="ignore", invalid="ignore"):
        for k, eta in enumerate(rates):
            loss, gw, gb, _ = weighted_loss_grad(weights, biases, Xs, ys, weighting)
            if not math.isfinite(loss):
                return (*monitor.final(weights, biases), losses, True)
            new_w = [W - eta * g for W, g in zip(weights, gw)]
            new_b = [b - eta * g for b, g in zip(biases, gb)]
            if not all(np.all(np.isfinite(a)) for a in (*new_w, *new_b)):
                losses.append(loss)
                return (*monitor.final(weights, biases), losses, True)
            weights, biases = new_w, new_b
            losses.append(loss)
            if (k + 1) % log_every == 0:
                logger.debug("epoch %d: weighted loss %.6g", k + 1, loss)
            if monitor.stop(weights, biases, k + 1):
                break
    return (*monitor.final(weights, biases), losses, False)

def sequential_step(sizes: tuple[int, ...], n_networks: int, weighting: str, jit: bool) -> Any:
    """The CasADi per-sample update, JIT-compiled if ``jit`` (see :func:`casadi_step`)."""
    if jit:
        # Generated C and shared objects go to a private temporary folder
        # (CasADi's default is the working directory), removed with it once
        # the compiled step is loaded (a loaded shared object needs no file).
        with tempfile.TemporaryDirectory(prefix="pwaopt-jit-") as jit_dir:
            jit_opts = {
                "jit": True, "compiler": "shell", "jit_name": "mlp_step", "jit_temp_suffix": True,
                "jit_cleanup": False, "jit_options": {"flags": ["-O2"], "directory": jit_dir + os.sep},
            }
            try:
                return casadi_step(sizes, n_networks, weighting, jit_opts)
            except RuntimeError as exc:  # no C compiler
                warnings.warn(
                    f"CasADi JIT compilation failed ({exc}); using the virtual machine",
                    UserWarning,
                    stacklevel=4,
                )
    return casadi_step(sizes, n_networks, weighting)

def train_sequential(
    weights: list[np.ndarray],
    biases: list[np.ndarray],
    Xs: np.ndarray,
    ys: np.ndarray,
    rates: np.ndarray,
    sizes: tuple[int, ...],
    n_networks: int,
    rng: np.random.Generator,
    step: Any,
    weighting: str,
    monitor: Monitor,
) -> tuple[list[np.ndarray], list[np.ndarray], list[float], bool]:
    """Per-sample updates (the sequential step ``step``), shuffled every epoch, folded by CasADi.

    Returns as :func:`train_batch`.
    """
    n = Xs.shape[0]
    epoch_fn = step.fold(n)
    theta = pack(weights, biases)
    losses: list[float] = []
    log_every = max(1, len(rates) // 10)
    XT = np.ascontiguousarray(Xs.T)
    with np.errstate(over="ignore", invalid="ignore"):
        for k, eta in enumerate(rates):
            order = rng.permutation(n)
            new_theta = np.asarray(
                epoch_fn(theta, XT[:, order], ys[None, order], np.full((1, n), eta))
            ).ravel()
            if not np.all(np.isfinite(new_theta)):
                return (*monitor.final(*unpack(theta, sizes, n_networks)), losses, True)
            w, b = unpack(new_theta, sizes, n_networks)
            loss = weighted_loss(w, b, Xs, ys, weighting)
            if not math.isfinite(loss):
                return (*monitor.final(*unpack(theta, sizes, n_networks)), losses, True)
            theta = new_theta
            losses.append(loss)
            if (k + 1) % log_every == 0:
                logger.debug("epoch %d: weighted loss %.6g", k + 1, loss)
            if monitor.stop(w, b, k + 1):
                break
    return (*monitor.final(*unpack(theta, sizes, n_networks)), losses, False)
