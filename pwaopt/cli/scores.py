"""Scores a command prints: Fit (3.27) and RMS error, one step and free run, with divergence reported once."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from pwaopt.cli.records import Record

__all__ = ["Scores", "check_model_size", "evaluate", "fit_rms", "free_run"]


@dataclass(frozen=True)
class Scores:
    """One-step and free-run Fit (3.27) and RMS error of a model on a record, over t >= max(na, nb)."""

    n: int
    fit_one: str
    rms_one: str
    fit_sim: str
    rms_sim: str
    rms_sim_value: float
    pred: np.ndarray
    sim: np.ndarray

    def text(self) -> str:
        """``one-step F (RMS e), free run F (RMS e)``."""
        return f"one-step {self.fit_one} (RMS {self.rms_one}), free run {self.fit_sim} (RMS {self.rms_sim})"


def fit_rms(y: np.ndarray, y_hat: np.ndarray) -> tuple[str, str, float]:
    """Fit (3.27) and RMS error texts of ``y_hat`` (NaN where it has no value) against ``y``, and the RMS."""
    from pwaopt.exceptions import DataError
    from pwaopt.metrics import fit_percent, rmse

    if not np.all(np.isfinite(y_hat)):
        return "n/a (diverged)", "diverged", float("inf")
    with np.errstate(over="ignore", invalid="ignore"):
        rms = rmse(y, y_hat)
        try:
            fit = fit_percent(y, y_hat)
            fit_text = f"{fit:.2f} %" if np.isfinite(fit) else "n/a (diverged)"
        except DataError:  # a constant measured output
            fit_text = "n/a (constant output)"
    return fit_text, (f"{rms:.6g}" if np.isfinite(rms) else "overflow"), rms


def free_run(model: Any, u: Any, y: np.ndarray, what: str) -> np.ndarray:
    """Free run of ``model`` from the first measured outputs of ``y``, its divergence reported once.

    The divergence rule (:func:`pwaopt._validation.divergence_bound`) with the
    measured output as the data: a DivergenceWarning names the first sample
    whose |y| exceeds 1e3 times the largest measured |y|, or, when the
    model's own free run stopped earlier (its bound, from its training data),
    the model's warning is passed on with ``what`` in front.
    """
    from pwaopt._validation import divergence_bound, first_divergence
    from pwaopt.exceptions import DivergenceWarning

    n0 = model.n_start
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sim = model.simulate(u, y[:n0])
    own = [w for w in caught if issubclass(w.category, DivergenceWarning)]
    for w in caught:
        if w not in own:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    finite = np.isfinite(sim)
    stop = int(np.flatnonzero(~finite)[0]) if not finite.all() else None
    bound = divergence_bound(y)
    t = first_divergence(np.where(finite, sim, 0.0), bound)
    if t is not None and (stop is None or t < stop):
        warnings.warn(f"the free run of {what} diverged at sample t={t}: |y| = {abs(sim[t]):.3g} exceeds {bound:.3g} "
                      "(1e3 x the largest measured |y|)", DivergenceWarning, stacklevel=2)
    elif stop is not None:
        text = "; ".join(str(w.message) for w in own) or f"the run stopped at sample t={stop} (not finite)"
        warnings.warn(f"the free run of {what}: {text}", DivergenceWarning, stacklevel=2)
    return sim


def evaluate(model: Any, rec: Record, what: str) -> Scores:
    """Scores of ``model`` on ``rec``; warns (DivergenceWarning) when its free run diverges."""
    n0 = model.n_start
    pred = model.predict(rec.u, rec.y)
    sim = free_run(model, rec.u, rec.y, f"{what} on {rec.label}")
    f1, r1, _ = fit_rms(rec.y[n0:], pred[n0:])
    fs, rs, rsv = fit_rms(rec.y[n0:], sim[n0:])
    return Scores(n=rec.n, fit_one=f1, rms_one=r1, fit_sim=fs, rms_sim=rs, rms_sim_value=rsv, pred=pred, sim=sim)


def check_model_size(n_samples: int, N: int, na: int, nb: int, n_u: int, what: str) -> None:
    """Refuse up front a PWARX whose N models have more parameters than the record's regressors allow."""
    from pwaopt._validation import check_samples_per_model
    from pwaopt.exceptions import DataError

    n0 = max(na, nb)
    d = na + nb * n_u + 1
    try:
        check_samples_per_model(max(n_samples - n0, 0), N, d, what=f"{what} ({n_samples} samples)", startup=n0)
    except DataError as exc:
        raise DataError(f"-N {N} with --na {na} --nb {nb}: {exc}") from None
