"""The descent of the joint refinement (:mod:`pwaopt.pwarx.joint`): its loss, its two steps and their record.

:class:`Problem` holds what every descent of one run shares; :meth:`Problem.descend`
alternates the submodel step (IRLS on each region's samples) and the
partition step (cost-weighted labels, the classifier refitted, backtracking
over the share of samples moved), and :meth:`Problem.escape` runs the
split-merge trials of :mod:`pwaopt.pwarx.joint_moves` from a descent's best
iterate.  The equations and choices are documented in :mod:`pwaopt.pwarx.joint`.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from pwaopt.classifiers import misclassification_costs
from pwaopt.classifiers.base import Classifier
from pwaopt.exceptions import SolverError
from pwaopt.pwarx.joint_moves import escape_pairs, local_best, split_merge_labels
from pwaopt.pwarx.stability import stable_weighted_lstsq

__all__ = ["HUBER_SIGMAS", "Descent", "Problem", "cost", "fit_partition", "huber_threshold", "keeping_choice",
           "loss_values", "partition_weights", "refit_submodels", "start_point"]

logger = logging.getLogger(__name__)

#: Huber threshold in robust noise standard deviations.
HUBER_SIGMAS = 3.0
#: IRLS sweeps of the Huber submodel step per joint iteration.
_IRLS_SWEEPS = 5
#: Shares of the samples to move (largest gains first) tried in turn by the partition step.
_MOVE_SHARES = (1.0, 0.5, 0.25, 0.1)


def huber_threshold(E: np.ndarray, Y: np.ndarray) -> float:
    """The Huber threshold of the module docstring from the errors ``E`` (n, N) of every submodel."""
    best = np.min(np.abs(E), axis=1)
    sigma = 1.4826 * float(np.median(best))
    floor = 1e-6 * max(float(np.std(Y)), float(np.finfo(float).tiny))
    return max(HUBER_SIGMAS * sigma, floor)


def loss_values(E: np.ndarray, threshold: float) -> np.ndarray:
    """``rho(E)`` elementwise: Huber with ``threshold``, or ``E^2 / 2`` for ``threshold = inf``."""
    a = np.abs(E)
    if not np.isfinite(threshold):
        return 0.5 * E * E
    return np.where(a <= threshold, 0.5 * E * E, threshold * a - 0.5 * threshold * threshold)


def cost(Phi: np.ndarray, Y: np.ndarray, theta: np.ndarray, modes: np.ndarray, threshold: float) -> float:
    e = Y - np.einsum("ij,ij->i", Phi, theta[modes])
    return float(np.mean(loss_values(e, threshold)))


def refit_submodels(
    Phi: np.ndarray, Y: np.ndarray, theta: np.ndarray, modes: np.ndarray, threshold: float,
    na: int, margin: float | None,
) -> np.ndarray:
    """Step 1: (IR)LS refit of every submodel on its region's samples; regions too small keep theirs."""
    out = theta.copy()
    d = Phi.shape[1]
    sweeps = 1 if not np.isfinite(threshold) else _IRLS_SWEEPS
    for j in range(theta.shape[0]):
        sel = modes == j
        if np.count_nonzero(sel) < d:
            continue
        P, y = Phi[sel], Y[sel]
        if np.linalg.matrix_rank(P) < d:
            continue
        th = out[j]
        for _ in range(sweeps):
            a = np.abs(y - P @ th)
            w = np.ones_like(a) if not np.isfinite(threshold) else threshold / np.maximum(a, threshold)
            if margin is None:
                sw = np.sqrt(w)
                th = np.linalg.lstsq(P * sw[:, None], y * sw, rcond=None)[0]
            else:
                th = stable_weighted_lstsq(P, y, w, na, margin, th)
        if np.mean(loss_values(y - P @ th, threshold)) <= np.mean(loss_values(y - P @ out[j], threshold)):
            out[j] = th
    return out


def partition_weights(R: np.ndarray, cap: float) -> np.ndarray | None:
    """Sample weights of the partition fit: misclassification costs in ``R``, capped at ``cap``, over ``cap``.

    ``min(1, c_t / cap)`` with ``c_t`` the gap between the best and second
    best loss (:func:`pwaopt.classifiers.misclassification_costs`).  The cap
    (choice): the loss of an error of one Huber threshold (three noise
    standard deviations), ``cap = rho(c) = c^2 / 2``.  Below it a label is
    decided by noise and weighs in proportion to its cost; above it every
    sample weighs the same.  Uncapped costs grow with the distance from the
    boundary (the submodels diverge there), so samples far from it, which
    any partition classifies right, outweigh the ones that place it; the
    soft-margin classifiers then tilt the boundary (measured: a 3-region
    system whose boundary normal [1, -0.3, -0.8] was fitted as
    [1, -0.28, -0.55] with uncapped and [1, -0.31, -0.79] with capped
    weights; a noiseless 2-region system, one-step validation Fit 93.3 %
    uncapped, 100 % capped).  ``None`` (equal weights) when no cost is positive.
    """
    if R.shape[1] < 2:
        return None
    cost = misclassification_costs(R, squared=True)
    if not np.any(cost > 0):
        return None
    return np.minimum(cost, cap) / cap


def fit_partition(
    make_classifier: Callable[[], Classifier], C: np.ndarray, R: np.ndarray, labels: np.ndarray, cap: float
) -> Classifier:
    """A classifier fitted to ``labels``, each sample weighted by :func:`partition_weights`."""
    return make_classifier().fit(C, labels, R.shape[1], sample_weight=partition_weights(R, cap))


def keeping_choice(make_classifier: Callable[[], Classifier], fitted: Classifier) -> Callable[[], Classifier]:
    """``make_classifier`` with the hyperparameters ``fitted`` chose at its fit (``selected_params_``), if any.

    A kind that chooses its own structure when fitted (``"pairwise-select"``:
    one piece per mode or several, by a held-out rule) makes that choice on
    the run's first partition; the later refits keep it, so the rule runs
    once per start and the partition steps compare partitions of one kind.
    """
    params = getattr(fitted, "selected_params_", None)
    if not params:
        return make_classifier
    return lambda: make_classifier().set_params(**params)


def _partition_step(
    make_classifier: Callable[[], Classifier], C: np.ndarray, Phi: np.ndarray, Y: np.ndarray,
    theta: np.ndarray, modes: np.ndarray, J: float, threshold: float, cap: float, neighbours: np.ndarray | None,
) -> tuple[tuple[Classifier, np.ndarray, float] | None, tuple[Classifier, np.ndarray, float] | None]:
    """Step 2 with backtracking: ``(accepted, full)`` partitions ``(classifier, modes, J)``.

    The samples whose region is not their submodel of least loss (among the
    regions of their ``neighbours``, :func:`pwaopt.pwarx.joint_moves.local_best`;
    among all with ``None``) are moved
    to that submodel: all of them (``full``), then only the half, quarter
    and tenth of largest gain (a classifier cannot always draw every move at
    once; smaller moves keep the new partition close to the current one, as
    a proximal step).  ``accepted`` is the first candidate whose J is below
    ``J`` (None if none is); ``full`` is None when no sample wants to move
    or no candidate could be fitted (a classifier's solver failed on each).
    """
    R = loss_values(Y[:, None] - Phi @ theta.T, threshold)
    best = local_best(R, modes, neighbours)
    idx = np.arange(R.shape[0])
    gain = R[idx, modes] - R[idx, best]
    moved = gain > 0
    if not np.any(moved):
        return None, None
    full = None
    for share in _MOVE_SHARES:
        cut = np.quantile(gain[moved], 1.0 - share) if share < 1.0 else 0.0
        labels = np.where(moved & (gain >= cut), best, modes)
        try:
            clf = fit_partition(make_classifier, C, R, labels, cap)
        except SolverError as exc:  # a candidate the classifier cannot fit is no candidate
            logger.info("joint partition step: a candidate fit failed (%s); skipped", exc)
            continue
        new_modes = clf.predict(C)
        cand = (clf, new_modes, cost(Phi, Y, theta, new_modes, threshold))
        full = cand if full is None else full
        if cand[2] < J:
            return cand, full
    return None, full


@dataclass
class Descent:
    """A run's record: the best iterate ``(J, theta, classifier, modes)``, the costs, the sweeps."""

    best: tuple[float, np.ndarray, Classifier, np.ndarray]
    history: list[float]
    best_history: list[float]
    n_iter: int = 0
    rejected: int = 0
    converged: bool = False
    escapes: int = 0

    def extend(self, trial: Descent) -> None:
        """Append ``trial`` (a descent from another start); its best is kept if lower."""
        J_best = self.best[0]
        self.history += trial.history
        self.best_history += [min(b, J_best) for b in trial.best_history]
        self.n_iter += trial.n_iter
        self.rejected += trial.rejected
        if trial.best[0] < J_best:
            self.best = trial.best


@dataclass
class Problem:
    """What every descent of one :func:`joint_fit` run shares (data, loss, partition kind, options)."""

    Phi: np.ndarray
    Y: np.ndarray
    C: np.ndarray
    Z: np.ndarray
    neighbours: np.ndarray | None
    make_classifier: Callable[[], Classifier]
    threshold: float
    cap: float
    max_iter: int
    tol: float
    patience: int
    na: int
    margin: float | None
    #: Whether :meth:`refine` ends with :meth:`polish` (``moves="local-global"``).
    polish_last: bool = False

    def losses(self, theta: np.ndarray) -> np.ndarray:
        return loss_values(self.Y[:, None] - self.Phi @ theta.T, self.threshold)

    def descend(self, theta: np.ndarray, clf: Classifier) -> Descent:
        """The alternation of the module docstring from ``(theta, clf)``: at most ``max_iter`` sweeps."""
        Phi, Y, threshold = self.Phi, self.Y, self.threshold
        J, theta, clf, modes = start_point(self, theta, clf)
        run = Descent((J, theta, clf, modes), [J], [J])
        stall = 0
        for run.n_iter in range(1, self.max_iter + 1):
            best_before = run.best[0]  # a sweep improves by both of its steps
            theta_new = refit_submodels(Phi, Y, theta, modes, threshold, self.na, self.margin)
            J_sub = cost(Phi, Y, theta_new, modes, threshold)
            if J_sub > J:  # rounding of a rank-poor refit: keep the old submodels
                theta_new, J_sub = theta, J
            if J_sub < run.best[0]:
                run.best = (J_sub, theta_new, clf, modes)
            accepted, full = _partition_step(self.make_classifier, self.C, Phi, Y, theta_new, modes, J_sub,
                                             threshold, self.cap, self.neighbours)
            theta = theta_new
            if full is None:  # every sample is in the region of its best submodel: a fixed point
                run.history.append(J_sub)
                run.best_history.append(run.best[0])
                run.converged = True
                break
            if accepted is None:  # explore: the full move, although it raises J (the best iterate is kept)
                run.rejected += 1
                accepted = full
            clf, modes, J_new = accepted
            run.history.append(J_new)
            logger.debug("joint sweep %d: J %.6g -> %.6g", run.n_iter, J, J_new)
            J = J_new
            if J < run.best[0]:
                run.best = (J, theta, clf, modes)
            improved = run.best[0] < best_before * (1.0 - self.tol)
            run.best_history.append(run.best[0])
            stall = 0 if improved else stall + 1
            if stall >= self.patience:
                run.converged = True
                break
        return run

    def polish(self, run: Descent) -> Descent:
        """One descent with global moves from ``run``'s best iterate, appended to ``run`` (kept if J falls).

        The ``"local-global"`` moves' last step (:mod:`pwaopt.pwarx.joint_moves`): every
        sample may move to the submodel of least loss among all N, so a region
        that local moves lost can come back; ``best_history`` stays non-increasing.
        """
        _, theta, clf, _ = run.best
        run.extend(replace(self, neighbours=None, polish_last=False).descend(theta, clf))
        return run

    def refine(self, theta: np.ndarray, clf: Classifier, escapes: int) -> Descent:
        """The whole refinement from ``(theta, clf)``: the descent, its split-merge trials, and the polish if set."""
        run = self.escape(self.descend(theta, clf), escapes)
        return self.polish(run) if self.polish_last else run

    def escape(self, run: Descent, escapes: int) -> Descent:
        """Split-merge trials (:mod:`pwaopt.pwarx.joint_moves`) from ``run``'s best iterate.

        At most ``escapes`` trials, in the order of
        :func:`~pwaopt.pwarx.joint_moves.escape_pairs`; each refits the
        submodels and the partition on
        :func:`~pwaopt.pwarx.joint_moves.split_merge_labels` and descends
        from there.  A trial that lowers the best J by more than ``tol``
        times it is kept (``run.escapes`` counts them) and the next trials
        start from it; the trials end at the first round in which none is
        kept.  Every trial's costs are appended to ``run``'s record, so
        ``best_history`` stays non-increasing.
        """
        trials = 0
        while trials < escapes:
            J_best, theta, _, modes = run.best
            R = self.losses(theta)
            kept = False
            for m, s in escape_pairs(R, modes)[: escapes - trials]:
                trials += 1
                labels = split_merge_labels(R, modes, self.Z, m, s)
                if labels is None:
                    continue
                th = refit_submodels(self.Phi, self.Y, theta, labels, self.threshold, self.na, self.margin)
                try:
                    clf = fit_partition(self.make_classifier, self.C, self.losses(th), labels, self.cap)
                except SolverError as exc:
                    logger.info("joint escape: the partition of a split-merge trial failed (%s); skipped", exc)
                    continue
                run.extend(self.descend(th, clf))
                kept = run.best[0] < J_best * (1.0 - self.tol)
                logger.debug("joint escape (merge %d, split %d): J %.6g -> %.6g%s", m, s, J_best, run.best[0],
                             " kept" if kept else "")
                if kept:
                    run.escapes += 1
                    break
            if not kept:
                break
        return run


def start_point(problem: Problem, theta: np.ndarray, clf: Classifier) -> tuple[float, np.ndarray, Classifier,
                                                                                   np.ndarray]:
    """``(J, theta, classifier, modes)`` of a start."""
    modes = clf.predict(problem.C)
    return cost(problem.Phi, problem.Y, theta, modes, problem.threshold), theta, clf, modes
