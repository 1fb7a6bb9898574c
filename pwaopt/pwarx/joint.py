"""Joint refinement of the partition and the submodels of a hard PWARX model.

The two-step identification of chapter 3 fits the submodels theta_1..theta_N
first (section 3.3) and the partition afterwards, to labels (section 3.4).
The hard model it produces predicts ``y_hat(t+1) = phi(t)^T theta_h(x(t))``
(3.3), (3.9); nothing in the two steps minimises the error of *that*
predictor.  :func:`joint_fit` does, by alternating two steps that each
lower the hard model's one-step cost (after PARC, Bemporad 2023)::

    J(theta, h) = (1/n) sum_t rho( y(t+1) - phi(t)^T theta_h(c(t)) )      c(t) = x(t) or x~(t)

1. **submodels given the partition**: every theta_j is re-fitted by
   (iteratively re-)weighted least squares on the samples its region
   ``{t : h(c(t)) = j}`` holds.  For ``rho(e) = e^2`` this is the exact
   minimiser; for the Huber loss it is the majorise-minimise (IRLS) step,
   which never increases J;
2. **partition given the submodels**: every sample is labelled by the
   submodel of least loss, weighted by what a wrong region costs,
   ``c_t = rho_(2)(t) - rho_(1)(t)`` (the gap between its best and second
   best submodel, :func:`pwaopt.classifiers.misclassification_costs`), and
   the classifier is re-fitted with these weights.  A classifier does not
   minimise J exactly, so the new partition is kept only if it lowers J.

Every accepted iterate therefore has a cost no larger than the one before
(``JointResult.cost_history`` is non-increasing), and the iteration stops
when a sweep lowers J by less than ``tol`` times J, when the partition step
is rejected (the submodel step alone would then return the same theta), or
after ``max_iter`` sweeps.

Loss (choice, documented here): the default ``"huber"``,
``rho(e) = e^2/2`` for ``|e| <= c`` and ``c |e| - c^2/2`` beyond, with
``c = 3 * 1.4826 * median(|e_best(t)|)`` (three robust noise standard
deviations of the starting model's best-submodel residuals, floored at
``1e-6 std(y)``), fixed for the whole run so that J is one function.
Near a boundary of a discontinuous PWA system the measured regressor (noisy
outputs) can lie on the wrong side of the true boundary; such samples carry
errors of the size of the jump, and least squares lets them pull every
submodel (measured on a 3-region system at noise std 0.01: parameter error
0.06-0.17 after squared-loss refinement, 0.004-0.007 with the Huber loss).
``"squared"`` gives the plain least-squares cost.

Stability (option): with ``stable_margin`` the start's submodels are first
projected onto the stable set (:func:`pwaopt.pwarx.stability.project_stable`)
and every refitted submodel's autoregressive part has spectral radius at
most ``1 - stable_margin`` (:func:`pwaopt.pwarx.stability.stable_weighted_lstsq`),
so every iterate, and the model returned, is stable submodel by submodel.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pwaopt._validation import Constraint, check_declared, check_real
from pwaopt.classifiers import misclassification_costs
from pwaopt.classifiers.base import Classifier
from pwaopt.exceptions import DataError, SolverError
from pwaopt.pwarx.stability import check_margin, project_stable, stable_weighted_lstsq

__all__ = ["CLUSTER_GAMMAS", "JOINT_LOSSES", "JointResult", "cluster_start", "huber_threshold", "joint_fit",
           "joint_identify", "loss_values", "partition_weights"]

logger = logging.getLogger(__name__)

#: Losses of :func:`joint_fit`.
JOINT_LOSSES: tuple[str, ...] = ("huber", "squared")
#: Huber threshold in robust noise standard deviations.
HUBER_SIGMAS = 3.0
#: IRLS sweeps of the Huber submodel step per joint iteration.
_IRLS_SWEEPS = 5
#: Weights ``gamma`` of the distance term of the clustering starts of :func:`joint_identify`.
CLUSTER_GAMMAS: tuple[float, ...] = (1.0,)
#: The options of :func:`joint_fit` and :func:`joint_identify` and what they must be; PWARX's
#: ``refinement_options`` are checked by the same table (:data:`pwaopt.pwarx.params.REFINEMENT_OPTIONS`).
JOINT_OPTIONS: dict[str, Constraint] = {
    "loss": Constraint("choice", choices=JOINT_LOSSES),
    "max_iter": Constraint("int", minimum=0),
    "tol": Constraint("real", minimum=0.0),
    "patience": Constraint("int", minimum=1),
    "cluster_gammas": Constraint("reals", minimum=0.0, strict=True),
}
#: Shares of the samples to move (largest gains first) tried in turn by the partition step.
_MOVE_SHARES = (1.0, 0.5, 0.25, 0.1)


@dataclass(frozen=True)
class JointResult:
    """Outcome of :func:`joint_fit`.

    Attributes
    ----------
    theta : ndarray of shape (N, n_phi)
        Refined submodel parameters.
    classifier : Classifier
        Refined partition (a fitted classifier on the classifier input).
    labels : ndarray of int64
        Region of every training sample under ``classifier``.
    cost, initial_cost : float
        ``J`` of the module docstring at the end and at the start.
    cost_history : ndarray
        ``J`` of every iterate (after each partition step), starting with
        ``initial_cost``; it may rise where the partition step explores.
    best_history : ndarray
        ``J`` of the kept (best) model after every sweep, starting with
        ``initial_cost``: non-increasing, and its last entry is ``cost``.
    n_iter : int
        Sweeps run.
    converged : bool
        Whether a stopping test (relative decrease below ``tol`` or a
        rejected partition step) ended the run before ``max_iter``.
    partition_rejected : int
        Sweeps whose partition step did not lower J (its result was not kept).
    loss : str
        ``"huber"`` or ``"squared"``.
    threshold : float
        Huber threshold ``c`` (``inf`` for the squared loss).
    seconds : float
        Wall time.
    start : str
        Which start the run began from (:func:`joint_identify` names them).
    """

    theta: np.ndarray
    classifier: Classifier
    labels: np.ndarray
    cost: float
    initial_cost: float
    cost_history: np.ndarray = field(repr=False)
    best_history: np.ndarray = field(repr=False)
    n_iter: int
    converged: bool
    partition_rejected: int
    loss: str
    threshold: float
    seconds: float
    start: str = "given"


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


def _cost(Phi: np.ndarray, Y: np.ndarray, theta: np.ndarray, modes: np.ndarray, threshold: float) -> float:
    e = Y - np.einsum("ij,ij->i", Phi, theta[modes])
    return float(np.mean(loss_values(e, threshold)))


def _refit_submodels(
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


def _fit_partition(
    make_classifier: Callable[[], Classifier], C: np.ndarray, R: np.ndarray, labels: np.ndarray, cap: float
) -> Classifier:
    """A classifier fitted to ``labels``, each sample weighted by :func:`partition_weights`."""
    return make_classifier().fit(C, labels, R.shape[1], sample_weight=partition_weights(R, cap))


def _keeping_choice(make_classifier: Callable[[], Classifier], fitted: Classifier) -> Callable[[], Classifier]:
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
    theta: np.ndarray, modes: np.ndarray, J: float, threshold: float, cap: float,
) -> tuple[tuple[Classifier, np.ndarray, float] | None, tuple[Classifier, np.ndarray, float] | None]:
    """Step 2 with backtracking: ``(accepted, full)`` partitions ``(classifier, modes, J)``.

    The samples whose region is not their submodel of least loss are moved
    to that submodel: all of them (``full``), then only the half, quarter
    and tenth of largest gain (a classifier cannot always draw every move at
    once; smaller moves keep the new partition close to the current one, as
    a proximal step).  ``accepted`` is the first candidate whose J is below
    ``J`` (None if none is); ``full`` is None when no sample wants to move
    or no candidate could be fitted (a classifier's solver failed on each).
    """
    R = loss_values(Y[:, None] - Phi @ theta.T, threshold)
    best = np.argmin(R, axis=1)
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
            clf = _fit_partition(make_classifier, C, R, labels, cap)
        except SolverError as exc:  # a candidate the classifier cannot fit is no candidate
            logger.info("joint partition step: a candidate fit failed (%s); skipped", exc)
            continue
        new_modes = clf.predict(C)
        cand = (clf, new_modes, _cost(Phi, Y, theta, new_modes, threshold))
        full = cand if full is None else full
        if cand[2] < J:
            return cand, full
    return None, full


def joint_fit(
    Phi: Any,
    Y: Any,
    C: Any,
    theta: Any,
    classifier: Classifier | None,
    make_classifier: Callable[[], Classifier],
    *,
    loss: str = "huber",
    max_iter: int = 20,
    tol: float = 1e-4,
    patience: int = 2,
    na: int = 0,
    stable_margin: float | None = None,
    threshold: float | None = None,
    start: str = "given",
) -> JointResult:
    """Alternate submodel and partition refits of a hard PWARX model (module docstring).

    Parameters
    ----------
    Phi : array_like of shape (n, n_phi)
        Rows ``phi(t) = [x(t); 1]`` (3.3).
    Y : array_like of shape (n,)
        Targets ``y(t+1)``.
    C : array_like of shape (n, n_c)
        Classifier inputs (x(t) or x~(t)) of the same samples.
    theta : array_like of shape (N, n_phi)
        Starting submodels (e.g. from LHM).
    classifier : Classifier or None
        Starting partition, fitted on ``C`` with N classes; ``None`` fits it
        by the partition step (cost-weighted labels of ``theta``).  The
        hyperparameters it chose when fitted (``selected_params_``, see
        ``"pairwise-select"``) are kept for every later partition refit.
    make_classifier : callable
        Returns a new unfitted classifier (same kind and seed) for each partition refit.
    loss : {"huber", "squared"}, default "huber"
    max_iter : int, default 20
        Largest number of sweeps.
    tol : float, default 1e-4
        An iterate counts as an improvement when it lowers the best J by more than ``tol * J``.
    patience : int, default 2
        Stop after this many sweeps without an improvement.
    na : int, default 0
        Number of autoregressive parameters (first columns of ``Phi``), for ``stable_margin``.
    stable_margin : float, optional
        Keep every refitted submodel's AR part within spectral radius ``1 - stable_margin``.
    threshold : float, optional
        Huber threshold ``c`` (default: :func:`huber_threshold` of the start);
        give one value to compare the costs of several starts.
    start : str, default "given"
        Name of the start, recorded in the result.

    Returns
    -------
    JointResult

    Raises
    ------
    DataError
        On shapes that do not match.
    ValueError, TypeError
        On bad options.
    """
    t0 = time.perf_counter()
    Phi = np.asarray(Phi, dtype=float)
    Y = np.asarray(Y, dtype=float).reshape(-1)
    C = np.asarray(C, dtype=float)
    theta = np.array(theta, dtype=float)
    if Phi.ndim != 2 or Y.shape[0] != Phi.shape[0] or C.ndim != 2 or C.shape[0] != Phi.shape[0]:
        raise DataError(
            f"Phi (n, d), Y (n,) and C (n, n_c) must have the same rows, got {Phi.shape}, {Y.shape}, {C.shape}"
        )
    if theta.ndim != 2 or theta.shape[1] != Phi.shape[1]:
        raise DataError(f"theta must have shape (N, {Phi.shape[1]}), got {theta.shape}")
    loss, max_iter, tol, patience = check_declared(JOINT_OPTIONS, loss=loss, max_iter=max_iter, tol=tol,
                                                   patience=patience)
    margin = None if stable_margin is None else check_margin(stable_margin)
    if loss == "squared":
        threshold = np.inf
    elif threshold is None:
        threshold = huber_threshold(Y[:, None] - Phi @ theta.T, Y)
    else:
        threshold = check_real(threshold, "threshold", minimum=0.0, strict=True)

    if margin is not None and na:  # a stable start, so that every iterate kept is stable
        theta[:, :na] = np.array([project_stable(row[:na], margin) for row in theta])
    E0 = Y[:, None] - Phi @ theta.T
    c_noise = huber_threshold(E0, Y) if not np.isfinite(threshold) else threshold
    cap = 0.5 * c_noise * c_noise
    if classifier is None:
        R0 = loss_values(E0, threshold)
        classifier = _fit_partition(make_classifier, C, R0, np.argmin(R0, axis=1), cap)
    clf = classifier
    make_classifier = _keeping_choice(make_classifier, clf)
    modes = clf.predict(C)
    J = _cost(Phi, Y, theta, modes, threshold)
    history = [J]
    best = (J, theta, clf, modes)
    best_history = [J]
    rejected = stall = n_iter = 0
    converged = False
    for n_iter in range(1, max_iter + 1):
        theta_new = _refit_submodels(Phi, Y, theta, modes, threshold, na, margin)
        J_sub = _cost(Phi, Y, theta_new, modes, threshold)
        if J_sub > J:  # rounding of a rank-poor refit: keep the old submodels
            theta_new, J_sub = theta, J
        if J_sub < best[0]:
            best = (J_sub, theta_new, clf, modes)
        accepted, full = _partition_step(make_classifier, C, Phi, Y, theta_new, modes, J_sub, threshold, cap)
        theta = theta_new
        if full is None:  # every sample is in the region of its best submodel: a fixed point
            history.append(J_sub)
            best_history.append(best[0])
            converged = True
            break
        if accepted is None:  # explore: the full move, although it raises J (the best iterate is kept)
            rejected += 1
            accepted = full
        clf, modes, J_new = accepted
        history.append(J_new)
        logger.debug("joint sweep %d: J %.6g -> %.6g", n_iter, J, J_new)
        J = J_new
        improved = J < best[0] * (1.0 - tol)
        if J < best[0]:
            best = (J, theta, clf, modes)
        best_history.append(best[0])
        stall = 0 if improved else stall + 1
        if stall >= patience:
            converged = True
            break
    J_best, theta, clf, modes = best
    return JointResult(
        theta=theta, classifier=clf, labels=np.asarray(modes, dtype=np.int64), cost=float(J_best),
        initial_cost=float(history[0]), cost_history=np.asarray(history),
        best_history=np.asarray(best_history), n_iter=n_iter, converged=converged,
        partition_rejected=rejected, loss=loss, threshold=float(threshold), seconds=time.perf_counter() - t0,
        start=start,
    )


def cluster_start(
    Phi: np.ndarray, Y: np.ndarray, C: np.ndarray, n_models: int, *, gamma: float, random_state: Any = None,
    max_iter: int = 50,
) -> tuple[np.ndarray, np.ndarray]:
    """Submodels and labels of a clustering that keeps the regions compact (a start for :func:`joint_fit`).

    k-means on the standardised classifier inputs ``z(t)``, then the
    assignment ``s(t) = argmin_j [ e_j(t)^2 + g ||z(t) - m_j||^2 ]`` with the
    least-squares submodel ``theta_j`` and the centroid ``m_j`` of every
    cluster, alternated until no label changes (at most ``max_iter`` times).
    ``g = gamma * mean_t min_j e_j(t)^2 / mean_t min_j ||z(t) - m_j||^2``
    weighs the two terms alike for ``gamma = 1``.  The distance term, as in
    the k-means part of PARC (Bemporad 2023), keeps every cluster a compact
    set that a polyhedral partition can draw; the error term makes clusters
    follow the dynamics.  Where the first-step labels of a smooth nonlinear
    system interleave (no polyhedral classifier can draw them; measured on
    nonlinear system 1 with N = 8: 24-46 % of the LHM labels reproduced),
    this start gives partitions that can.

    Returns
    -------
    theta : ndarray of shape (n_models, n_phi)
    labels : ndarray of int64, shape (n,)
    """
    from sklearn.cluster import KMeans

    from pwaopt.classifiers.base import sklearn_seed

    std = C.std(axis=0)
    Z = (C - C.mean(axis=0)) / np.where(std > 0, std, 1.0)
    labels = KMeans(n_models, n_init=3, random_state=sklearn_seed(random_state)).fit_predict(Z)
    d = Phi.shape[1]
    theta = np.zeros((n_models, d))
    centres = np.zeros((n_models, Z.shape[1]))
    for _ in range(max_iter):
        for j in range(n_models):
            sel = labels == j
            if np.count_nonzero(sel) >= d:
                theta[j] = np.linalg.lstsq(Phi[sel], Y[sel], rcond=None)[0]
            if np.any(sel):
                centres[j] = Z[sel].mean(axis=0)
        E2 = (Y[:, None] - Phi @ theta.T) ** 2
        D2 = ((Z[:, None, :] - centres[None, :, :]) ** 2).sum(axis=2)
        g = gamma * float(np.mean(E2.min(axis=1))) / max(float(np.mean(D2.min(axis=1))), np.finfo(float).tiny)
        new = np.argmin(E2 + g * D2, axis=1)
        if np.array_equal(new, labels):
            break
        labels = new
    return theta, labels.astype(np.int64)


def joint_identify(
    Phi: Any,
    Y: Any,
    C: Any,
    theta: Any,
    make_classifier: Callable[[], Classifier],
    *,
    loss: str = "huber",
    cluster_gammas: tuple[float, ...] = CLUSTER_GAMMAS,
    max_iter: int = 20,
    tol: float = 1e-4,
    patience: int = 2,
    na: int = 0,
    stable_margin: float | None = None,
    random_state: Any = None,
) -> tuple[JointResult, list[JointResult]]:
    """:func:`joint_fit` from several starts; the run of least cost J is kept.

    Starts: the first-step submodels ``theta`` with their cost-weighted
    labels (``"first step"``; the thesis's two-step model, refined), and one
    :func:`cluster_start` per entry of ``cluster_gammas`` (``"clusters,
    gamma=g"``).  Every run uses the Huber threshold of the first-step
    start, so their costs are one function and the choice is made on the
    training data alone.

    A start whose first partition the classifier cannot fit (its solver
    fails) is skipped and logged; a partition candidate that fails inside a
    run is skipped like a rejected one.

    Returns
    -------
    best : JointResult
    runs : list of JointResult
        Every run that could start, in the order of the starts.

    Raises
    ------
    SolverError
        If no start's partition could be fitted (the message names the other options).
    """
    Phi = np.asarray(Phi, dtype=float)
    Y = np.asarray(Y, dtype=float).reshape(-1)
    C = np.asarray(C, dtype=float)
    theta = np.array(theta, dtype=float)
    loss, gammas = check_declared(JOINT_OPTIONS, loss=loss, cluster_gammas=cluster_gammas)
    threshold = huber_threshold(Y[:, None] - Phi @ theta.T, Y) if loss == "huber" else np.inf
    opts: dict[str, Any] = {"loss": loss, "max_iter": max_iter, "tol": tol, "patience": patience, "na": na,
                            "stable_margin": stable_margin, "threshold": None if loss == "squared" else threshold}
    runs: list[JointResult] = []
    failed: list[str] = []
    try:
        runs.append(joint_fit(Phi, Y, C, theta, None, make_classifier, start="first step", **opts))
    except SolverError as exc:
        failed.append(f"first step: {exc}")
    n_models = theta.shape[0]
    if n_models > 1:
        for g in gammas:
            th0, labels = cluster_start(Phi, Y, C, n_models, gamma=g, random_state=random_state)
            R = loss_values(Y[:, None] - Phi @ th0.T, threshold)
            c_noise = huber_threshold(Y[:, None] - Phi @ theta.T, Y)
            try:
                clf = _fit_partition(make_classifier, C, R, labels, 0.5 * c_noise * c_noise)
                runs.append(joint_fit(Phi, Y, C, th0, clf, make_classifier, start=f"clusters, gamma={g:g}", **opts))
            except SolverError as exc:
                failed.append(f"clusters, gamma={g:g}: {exc}")
    if not runs:
        raise SolverError("joint refinement: the partition of every start could not be fitted (" + "; ".join(failed)
                          + "); try another classifier (e.g. 'rlp' or 'logistic') or refinement='none'")
    if failed:
        logger.warning("joint_identify: starts skipped because their partition could not be fitted: %s", failed)
    best = min(runs, key=lambda r: r.cost)
    logger.info("joint_identify: costs %s, kept %r", [f"{r.cost:.4g}" for r in runs], best.start)
    return best, runs
