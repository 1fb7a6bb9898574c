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

The best iterate is kept (``JointResult.best_history`` is non-increasing),
and a descent stops when ``patience`` sweeps in a row lower the best J by
less than ``tol`` times J, when no sample wants to move (a fixed point), or
after ``max_iter`` sweeps.

Moves (beyond PARC; :mod:`pwaopt.pwarx.joint_moves`): in the descent a sample
may only move to a region that holds one of its nearest samples (``moves=
"local"``, and the first part of the default ``"local-global"``), so every
candidate partition is a deformation of the current one
(the best of all N submodels, ``"global"``, interleaves on a smooth system
and the descent jumps; nonlinear system 1, N = 8, seed 0, first-step /
clustering start: J 0.0388 / 0.0424 with global moves in 14 / 2 sweeps,
0.0541 / 0.0358 with local moves in 17 / 4 sweeps, one-step test Fit 88.4 /
90.4 % and 87.1 / 92.4 %: local moves descend steadily, but only as far as
the start allows);
after the descent, ``escapes`` split-merge trials (merge the region that
costs least to lose, split the one of largest loss, descend again; kept
only if J falls) move regions to where the function needs them; with the
default ``"local-global"`` moves, one last descent with global moves from
the best iterate (kept only if J falls) can give back a region that the
local moves lost (:mod:`pwaopt.pwarx.joint_moves`, "Global polish").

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
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pwaopt._validation import Constraint, check_declared, check_int, check_real
from pwaopt.classifiers.base import Classifier
from pwaopt.exceptions import ConvergenceWarning, DataError, SolverError
from pwaopt.pwarx.joint_descent import (
    Descent,
    Problem,
    fit_partition,
    huber_threshold,
    keeping_choice,
    loss_values,
    partition_weights,
    start_point,
)
from pwaopt.pwarx.joint_moves import MOVES, neighbour_index, standardised
from pwaopt.pwarx.stability import check_margin, project_stable

__all__ = ["CLUSTER_GAMMAS", "JOINT_LOSSES", "JointResult", "cluster_start", "huber_threshold", "joint_fit",
           "joint_identify", "loss_values", "partition_weights"]

logger = logging.getLogger(__name__)

#: Losses of :func:`joint_fit`.
JOINT_LOSSES: tuple[str, ...] = ("huber", "squared")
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
    "moves": Constraint("choice", choices=MOVES),
    "escapes": Constraint("int", minimum=0),
}
#: Split-merge trials after the descent (:mod:`pwaopt.pwarx.joint_moves`).  Choice, on training cost and
#: partition fits only (nonlinear system 1, T = 4000, N = 8, data seeds 0-3, local moves, tol 1e-2): the
#: first trial lowered J by 0-25 % for 5-7 more partition fits, the later ones by 0-10 % for 5-10 fits
#: each, and a fit costs a fifth of a second here; one trial keeps the refinement within issue 12's
#: time target (a fifth of the MLP pipeline's time).
ESCAPES = 1
#: Relative decrease of J that counts as an improvement, and the sweeps without one before a descent
#: stops.  Protocol history: 1e-4 and 2 until 2026-12-20; with local moves a descent lowers J in many
#: small sweeps, and on the runs above tol 1e-2 with patience 1 ended within 1 % of the training J of
#: 1e-3/1 and 1e-2/2 with 29 partition fits against 45-47 (the rule: fewest fits within 5 % of the
#: least training J).
TOL = 1e-2
PATIENCE = 1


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
        ``initial_cost``; it may rise where the partition step explores and
        where a split-merge trial starts (its first partition).
    best_history : ndarray
        ``J`` of the kept (best) model after every sweep, starting with
        ``initial_cost``: non-increasing, and its last entry is ``cost``.
    n_iter : int
        Sweeps run, those of the split-merge trials included.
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
    escapes : int
        Split-merge trials that were kept (:mod:`pwaopt.pwarx.joint_moves`).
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
    escapes: int = 0


def _check_arrays(Phi: np.ndarray, Y: np.ndarray, C: np.ndarray, theta: np.ndarray) -> None:
    """A DataError unless ``Phi`` (n, d), ``Y`` (n,), ``C`` (n, n_c) and ``theta`` (N, d) agree and are finite."""
    if Phi.ndim != 2 or Y.shape[0] != Phi.shape[0] or C.ndim != 2 or C.shape[0] != Phi.shape[0]:
        raise DataError(
            f"Phi (n, d), Y (n,) and C (n, n_c) must have the same rows, got {Phi.shape}, {Y.shape}, {C.shape}"
        )
    if theta.ndim != 2 or theta.shape[1] != Phi.shape[1] or theta.shape[0] < 1:
        raise DataError(f"theta must have shape (N, {Phi.shape[1]}) with N >= 1, got {theta.shape}")
    for name, arr in (("Phi", Phi), ("Y", Y), ("C", C), ("theta", theta)):
        if not np.all(np.isfinite(arr)):
            raise DataError(f"{name} holds NaN or infinite values")


def _prepare(
    Phi: Any, Y: Any, C: Any, theta: Any, classifier: Classifier | None, make_classifier: Callable[[], Classifier],
    *, loss: str, max_iter: int, tol: float, patience: int, na: int, stable_margin: float | None,
    threshold: float | None, moves: str, escapes: int,
) -> tuple[Problem, np.ndarray, Classifier, int, str]:
    """The checks and set-up of :func:`joint_fit`: ``(problem, start theta, start partition, escapes, loss)``."""
    Phi = np.asarray(Phi, dtype=float)
    Y = np.asarray(Y, dtype=float).reshape(-1)
    C = np.asarray(C, dtype=float)
    theta = np.array(theta, dtype=float)
    _check_arrays(Phi, Y, C, theta)
    na = check_int(na, "na", minimum=0)
    if na >= Phi.shape[1]:
        raise DataError(f"na = {na} autoregressive parameters need more than {na} columns of Phi, got {Phi.shape[1]}")
    if classifier is not None and getattr(classifier, "n_classes_", theta.shape[0]) != theta.shape[0]:
        raise DataError(f"the classifier has {classifier.n_classes_} modes but theta has {theta.shape[0]} submodels")
    loss, max_iter, tol, patience, moves, escapes = check_declared(
        JOINT_OPTIONS, loss=loss, max_iter=max_iter, tol=tol, patience=patience, moves=moves, escapes=escapes)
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
        classifier = fit_partition(make_classifier, C, R0, np.argmin(R0, axis=1), cap)
    Z = standardised(C)
    problem = Problem(Phi, Y, C, Z, None if moves == "global" else neighbour_index(Z),
                       keeping_choice(make_classifier, classifier), float(threshold), cap, max_iter, tol, patience,
                       na, margin, polish_last=moves == "local-global")
    return problem, theta, classifier, escapes, loss


def _result(run: Descent, problem: Problem, loss: str, t0: float, start: str) -> JointResult:
    J_best, theta, clf, modes = run.best
    return JointResult(
        theta=theta, classifier=clf, labels=np.asarray(modes, dtype=np.int64), cost=float(J_best),
        initial_cost=float(run.history[0]), cost_history=np.asarray(run.history),
        best_history=np.asarray(run.best_history), n_iter=run.n_iter, converged=run.converged,
        partition_rejected=run.rejected, loss=loss, threshold=problem.threshold, seconds=time.perf_counter() - t0,
        start=start, escapes=run.escapes,
    )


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
    tol: float = TOL,
    patience: int = PATIENCE,
    na: int = 0,
    stable_margin: float | None = None,
    threshold: float | None = None,
    start: str = "given",
    moves: str = "local-global",
    escapes: int = ESCAPES,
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
    tol : float, default 1e-2
        An iterate counts as an improvement when it lowers the best J by more than ``tol * J``
        (:data:`TOL`).
    patience : int, default 1
        Stop after this many sweeps without an improvement (:data:`PATIENCE`).
    na : int, default 0
        Number of autoregressive parameters (first columns of ``Phi``), for ``stable_margin``.
    stable_margin : float, optional
        Keep every refitted submodel's AR part within spectral radius ``1 - stable_margin``.
    threshold : float, optional
        Huber threshold ``c`` (default: :func:`huber_threshold` of the start);
        give one value to compare the costs of several starts.
    start : str, default "given"
        Name of the start, recorded in the result.
    moves : {"local-global", "local", "global"}, default "local-global"
        Which submodels a sample may move to in the partition step: those of
        the regions of its nearest samples (``"local"``), or all
        (``"global"``); ``"local-global"``: local, then one descent with
        global moves from the best iterate, kept if it lowers J
        (:mod:`pwaopt.pwarx.joint_moves`).
    escapes : int, default 1
        Largest number of split-merge trials after the descent
        (:mod:`pwaopt.pwarx.joint_moves`; 0 for none).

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
    problem, theta, classifier, escapes, loss = _prepare(
        Phi, Y, C, theta, classifier, make_classifier, loss=loss, max_iter=max_iter, tol=tol, patience=patience,
        na=na, stable_margin=stable_margin, threshold=threshold, moves=moves, escapes=escapes)
    run = problem.refine(theta, classifier, escapes)
    return _result(run, problem, loss, t0, start)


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
    from threadpoolctl import threadpool_limits

    from pwaopt.classifiers.base import sklearn_seed

    Z = standardised(C)
    # one thread: on a few thousand points the OpenMP threads' start-up is most of the time (NL1, T = 4000,
    # N = 8: 0.2-0.3 s against 0.04 s on the shared 2-core machine), and the labels were the same (data seeds 0-3)
    # fewer distinct points than clusters leave clusters empty, which the loop below handles (their models stay
    # zero); this start then competes with the others on its cost J (joint_identify keeps the least), so
    # scikit-learn's warning about it is not passed on
    with threadpool_limits(limits=1), warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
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
    tol: float = TOL,
    patience: int = PATIENCE,
    na: int = 0,
    stable_margin: float | None = None,
    random_state: Any = None,
    moves: str = "local-global",
    escapes: int = ESCAPES,
) -> tuple[JointResult, list[JointResult]]:
    """:func:`joint_fit` from several starts; the run of least cost J is kept.

    Starts: the first-step submodels ``theta`` with their cost-weighted
    labels (``"first step"``; the thesis's two-step model, refined), and one
    :func:`cluster_start` per entry of ``cluster_gammas`` (``"clusters,
    gamma=g"``).  Every start uses the Huber threshold of the first-step
    start, so their costs are one function and the choice is made on the
    training data alone: the start of least J after its first partition is
    descended (:func:`joint_fit`, then its ``escapes`` split-merge trials);
    the others are returned as they started (``n_iter = 0``).  (Until
    2026-12-20 every start was descended and the least final J kept; the
    split-merge trials repair a start's allocation of regions, and on
    nonlinear system 1, N = 8, seed 0, the clustering start had the lower J
    both after its first partition, 0.045 against 0.26, and after
    descents with local moves, 0.027 against 0.028 with split-merge trials.)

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
    t0 = time.perf_counter()
    Phi = np.asarray(Phi, dtype=float)
    Y = np.asarray(Y, dtype=float).reshape(-1)
    C = np.asarray(C, dtype=float)
    theta = np.array(theta, dtype=float)
    _check_arrays(Phi, Y, C, theta)
    loss, gammas, escapes = check_declared(JOINT_OPTIONS, loss=loss, cluster_gammas=cluster_gammas,
                                           escapes=escapes)
    threshold = huber_threshold(Y[:, None] - Phi @ theta.T, Y) if loss == "huber" else np.inf
    opts: dict[str, Any] = {"loss": loss, "max_iter": max_iter, "tol": tol, "patience": patience, "na": na,
                            "stable_margin": stable_margin, "threshold": None if loss == "squared" else threshold,
                            "moves": moves, "escapes": 0}
    starts: list[tuple[Problem, np.ndarray, Classifier, str, float]] = []
    failed: list[str] = []

    def run_from(th: np.ndarray, clf: Classifier | None, name: str) -> None:
        t_start = time.perf_counter()
        problem, th, clf, _, _ = _prepare(Phi, Y, C, th, clf, make_classifier, **opts)
        starts.append((problem, th, clf, name, t_start))

    try:
        run_from(theta, None, "first step")
    except SolverError as exc:
        failed.append(f"first step: {exc}")
    n_models = theta.shape[0]
    if n_models > 1:
        for g in gammas:
            th0, labels = cluster_start(Phi, Y, C, n_models, gamma=g, random_state=random_state)
            R = loss_values(Y[:, None] - Phi @ th0.T, threshold)
            c_noise = huber_threshold(Y[:, None] - Phi @ theta.T, Y)
            try:
                clf = fit_partition(make_classifier, C, R, labels, 0.5 * c_noise * c_noise)
                run_from(th0, clf, f"clusters, gamma={g:g}")
            except SolverError as exc:
                failed.append(f"clusters, gamma={g:g}: {exc}")
    if not starts:
        raise SolverError("joint refinement: the partition of every start could not be fitted (" + "; ".join(failed)
                          + "); try another classifier (e.g. 'rlp' or 'logistic') or refinement='none'")
    if failed:
        logger.warning("joint_identify: starts skipped because their partition could not be fitted: %s", failed)
    points = [start_point(problem, th, clf) for problem, th, clf, _, _ in starts]
    first = [Descent(p, [p[0]], [p[0]]) for p in points]
    k = min(range(len(starts)), key=lambda i: points[i][0])
    problem, th, clf, name, _ = starts[k]
    first[k] = problem.refine(th, clf, escapes)
    results = [_result(run, st[0], loss, st[4], st[3]) for run, st in zip(first, starts)]
    logger.info("joint_identify: costs %s, kept %r, %d split-merge escapes (%.3g s)",
                [f"{r.cost:.4g}" for r in results], name, results[k].escapes, time.perf_counter() - t0)
    return results[k], results
