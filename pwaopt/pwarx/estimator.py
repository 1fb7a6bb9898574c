"""PWARX models identified in two steps (thesis chapter 3).

A piecewise-affine ARX model (3.1) switches among N affine ARX models::

    y(t+1) = phi(t)^T theta_sigma(t),   phi(t) = [x(t); 1]            (3.3)
    sigma(t) = h(x(t))          Classifier I,  section 3.4.1           (3.9)
    sigma(t) = h(x~(t))         Classifier II, section 3.4.2          (3.10)

with the regressor ``x(t) = [y(t), ..., y(t-na+1), u(t), ..., u(t-nb+1)]``
(pwaopt's order convention, see :mod:`pwaopt.regressors`; the thesis's
n_a, n_b are one less) and the modified regressor x~(t), which drops u(t)
(3.13).  :class:`PWARX` identifies it as the thesis does:

1. the parameters theta_1..theta_N by a first-step switched-regression
   method on phi(t) (LGM, LHM or any method of
   :func:`pwaopt.identification.get_method`), section 3.3;
2. the partition: every training sample is labelled by the model with the
   smallest ``|e_j(t)|`` and a classifier (:mod:`pwaopt.classifiers`) is
   trained on x(t) or x~(t), section 3.4;

and then (beyond the thesis, the default ``refinement="joint"``) refines the
partition and the submodels together for the hard model's one-step cost
(:mod:`pwaopt.pwarx.joint`).

Free-run guard (beyond the thesis, with ``refinement="joint"`` and no
``stable_margin``): a model fitted for its one-step cost can still diverge in
free run (measured on Cascaded Tanks, N = 3, na = nb = 3: a submodel of
spectral radius 1.35 takes the free run of its own estimation record to
infinity).  So ``fit`` simulates the model on its estimation record; if that
free run diverges, the joint refinement is run again with every submodel
Schur-stable with the margin :data:`SAFE_MARGIN`, and the stable model is
kept if its free run on the estimation record has the smaller error
(:attr:`PWARX.safe_margin_` then records the margin; a model that still
diverges is kept with a :class:`~pwaopt.exceptions.DivergenceWarning`).  A
model that does not diverge is never changed, so PWA systems with an
unstable mode (subsystem 1 of (3.22)) keep it.

Output limits (beyond the thesis): with ``output_limits=(lo, hi)`` every
prediction is saturated, ``y(t+1) = min(hi, max(lo, phi(t)^T theta_sigma(t)))``,
for a plant whose output is known to saturate (a tank's overflow level, an
actuator-limited speed).  The model stays piecewise affine: on the part of a
region where the affine submodel exceeds ``hi`` the constant submodel
``y(t+1) = hi`` is active.  ``fit`` then leaves the targets at or beyond a
limit out of both steps: such a target says only that the affine value is
beyond the limit (a censored sample), not what it is.

The model predicts one step ahead (:meth:`PWARX.predict`), simulates in
free run (:meth:`PWARX.simulate`), exports itself as a CasADi graph
(:meth:`PWARX.to_casadi`) and is saved as versioned, checksummed JSON
(:meth:`PWARX.save`, :meth:`PWARX.load`); no pickle.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Callable, Mapping
from typing import Any

import casadi as ca
import numpy as np
from sklearn.base import BaseEstimator

from pwaopt import classifiers as _classifiers
from pwaopt._validation import (
    as_array,
    as_generator,
    as_signal,
    check_samples_per_model,
    divergence_bound,
)
from pwaopt.classifiers.base import Classifier
from pwaopt.exceptions import ConvergenceWarning, DataError, DivergenceWarning
from pwaopt.identification import Method, as_method
from pwaopt.pwarx.base import PWARXModelBase, check_divergence_bound
from pwaopt.pwarx.joint import JointResult, joint_identify
from pwaopt.pwarx.kernels import (
    SCORE_KINDS,
    check_theta,
    hard_predictor_casadi,
    partition_from_parts,
    saturate,
    scores_casadi,
    simulation_cost,
)
from pwaopt.pwarx.layout import regressor_layout
from pwaopt.pwarx.model_file import FILE_FORMAT, model_class, pwarx_from_dict
from pwaopt.pwarx.params import DEFAULT_CLASSIFIER, REFINEMENTS, check_pwarx_params, make_classifier
from pwaopt.regressors import add_constant, arx_regressors, first_index

__all__ = ["DEFAULT_CLASSIFIER", "PWARX", "REFINEMENTS", "SAFE_MARGIN", "SCORE_KINDS"]

logger = logging.getLogger(__name__)

#: Stability margin of the free-run guard (module docstring): spectral radius at most 0.98, the margin the
#: ``tanks`` study's hard search used since pwaopt 0.2 (a choice, not tuned here).
SAFE_MARGIN = 0.02


def _first_step(method: Method, Phi: np.ndarray, Y: np.ndarray, n_models: int, seed: int, last: bool) -> Any:
    """The first step's fit; pwaopt's own warnings from it re-issued at the caller of ``PWARX.fit``.

    A first step that stops at its sweep limit says so in the identification
    layer's words ("increase max_iter or tol"); through a PWARX those are
    ``method_options``, so the re-issued ConvergenceWarning names them (and,
    unless the first step is the last, ``last=False``, says that the next
    steps start from its last iterate).  Warnings of other libraries keep
    their own origin, and every warning is passed on even when the fit
    raises.
    """
    fit, error = None, None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            fit = method.fit(Phi, Y, n_models, random_state=seed)
        except BaseException as exc:  # passed on below, after the warnings it gave
            error = exc
    for w in caught:
        message = str(w.message)
        ours = w.category.__module__.startswith("pwaopt") or issubclass(w.category, ConvergenceWarning)
        if not ours:
            warnings.warn_explicit(message, w.category, w.filename, w.lineno, source=w.source)
            continue
        if issubclass(w.category, ConvergenceWarning) and "max_iter" in message:
            message += " (through PWARX: method_options={'max_iter': ..., 'tol': ...}; pwaopt identify --sweeps S)"
            if not last:
                message += "; the next steps start from its last iterate"
        warnings.warn(message, w.category, stacklevel=3)
    if error is not None:
        raise error
    return fit


def _warn_beyond_limits(Y: np.ndarray, lo: float, hi: float, limits: Any) -> None:
    """Warn (at the caller of ``fit``) when targets lie strictly beyond the declared output limits."""
    beyond = (Y < lo) | (Y > hi)
    if np.any(beyond):
        excess = float(np.max(np.maximum(lo - Y, Y - hi)))
        warnings.warn(
            f"{int(beyond.sum())} of {Y.size} targets lie beyond output_limits={limits} (by up to {excess:.3g}); "
            "a saturated output reads at its limit, so the limits may be declared wrong; those targets are "
            "treated as censored (left out of the fit)", UserWarning, stacklevel=3,
        )


@model_class(FILE_FORMAT)
class PWARX(PWARXModelBase, BaseEstimator):
    """Piecewise-affine ARX model identified in two steps (thesis chapter 3), then jointly refined.

    Defaults (pwaopt 0.2, chosen for free-run accuracy of the hard model,
    measured in the ``pwa-regions`` and ``bench-regions`` studies): the
    partition is estimated on the full regressor x(t) (Classifier I) by
    pairwise robust linear programs, or several polyhedral pieces per mode
    where a held-out quarter of the samples shows that a mode is not convex
    (``"pairwise-select"``; polyhedral regions either way), and the two-step model is refined jointly (``refinement="joint"``,
    :func:`pwaopt.pwarx.joint.joint_identify`).  The thesis's own pipeline is
    ``PWARX(classifier="mlp", regressor=..., refinement="none")``;
    Classifier II (``regressor="modified"``) is needed by Method V only.

    Convex regions are not the best partition everywhere: on the thesis's
    smooth nonlinear systems 2 and 3 (N = 4) the MLP's regions simulate the
    test input (3.26) better (``pwaopt study refine-nl3``;
    docs/investigations.md: on NL3 three convex pieces per mode, still
    polyhedral, beat the defaults on the seeds they were chosen on, not on
    unseen ones).
    To choose among the families on the estimation record alone, use
    ``select_order(u, y, n_models=N, na=na, nb=nb,
    pwarx_grid=PARTITION_GRID, criterion="product")``
    (:mod:`pwaopt.pwarx.selection`; ``pwaopt identify --select
    --partitions``), whose ``model`` is fitted on the record's first 70 %
    (on the whole record with ``holdout="both-ends"``;
    ``clone(sel.model).fit(u, y)`` refits it on all of it); it costs a fit per
    family, which is why the defaults do not do it (on NL1 the MLP family
    alone takes about twice the defaults' time, ``pwaopt study
    bench-regions``).

    Parameters
    ----------
    n_models : int, default 4
        Number of affine submodels N.
    na, nb : int, default 2
        Numbers of output and input terms of x(t) (pwaopt's convention: the
        thesis's n_a + 1 and n_b + 1).
    method : str or Method, default "lhm"
        First-step method (section 3.3): ``"lhm"`` (least harmonic mean,
        the least noise-sensitive), ``"lgm"`` or any name of
        :func:`pwaopt.identification.method_names`; or a method object
        (:class:`~pwaopt.identification.LHM`, :class:`~pwaopt.identification.LGM`,
        :class:`~pwaopt.identification.Method`) holding its options, as
        ``classifier`` objects do (``PWARX(method=po.LHM(n_init=10))``).
    classifier : str or Classifier, default "pairwise-select"
        Second-step classifier (section 3.4): any name of
        :func:`pwaopt.classifiers.names` (``"mlp"``, ``"svm"``,
        ``"linear-svm"``, ``"logistic"``, ``"rlp"``, ``"pairwise"``,
        ``"polyhedral"``, ``"pairwise-select"``), or an unfitted
        :class:`~pwaopt.classifiers.Classifier` (cloned).
    regressor : {"standard", "modified"}, default "standard"
        Classifier input: the standard x(t) (Classifier I, (3.11)) or the
        modified regressor x~(t) without u(t) (Classifier II, (3.13), which
        keeps one-step-ahead control cheap and is what Method V needs).  The
        parameters always use the full phi(t) (Remark 3.1).
    method_options : dict, optional
        Keyword options of the first-step method (e.g. ``n_init``,
        ``max_iter``); unset options keep the method's defaults (with a
        method object, they update its options).
    classifier_options : dict, optional
        Hyperparameters of the classifier (e.g. ``hidden_layer_sizes``).
    random_state : int, numpy Generator or None
        Seed of every step (random starts, classifier initialisation,
        clustering start): same seed, same model.
    output_limits : (lo, hi), optional
        Known saturation of the output: predictions and free runs are
        clipped to ``[lo, hi]`` (either side ``None`` for no limit), and
        ``fit`` leaves the targets at or beyond a limit out (module docstring).
    refinement : {"joint", "none", "cost-sensitive"}, default "joint"
        ``"none"``: the thesis's two steps (the partition fitted to the
        labels, unweighted).  ``"cost-sensitive"``: the same two steps with
        the region fit of :func:`~pwaopt.classifiers.cost_sensitive_labels` (labels cleaned by
        their neighbours, each sample weighted by what misclassifying it
        costs); it keeps the first step's submodels and costs one classifier
        fit.  Measured gain for the convex ``"pairwise"`` kind (random
        polyhedral systems: mean free-run Fit 72.7 -> 79.7 %); mixed to worse
        for ``"mlp"`` (71.5 -> 68.9 %); ``"svm"`` not measured
        (docs/investigations.md).  ``"joint"``: the partition fitted to
        cost-weighted labels, then partition and submodels refined together
        to lower the hard model's one-step cost, from the two-step model and
        from a clustering start (:func:`~pwaopt.pwarx.joint.joint_identify`).
    refinement_options : dict, optional
        Options of the joint refinement: ``loss`` (``"huber"`` default, or
        ``"squared"``), ``max_iter`` (20), ``tol`` (1e-2), ``patience`` (1), ``moves``
        (``"local-global"``, ``"local"`` or ``"global"``), ``escapes`` (1), ``cluster_gammas``
        (``(1.0,)``; ``()`` for the two-step start alone).
    stable_margin : float, optional
        With ``refinement="joint"``: every refitted submodel's
        autoregressive part has spectral radius at most ``1 - stable_margin``
        (:mod:`pwaopt.pwarx.stability`).  ``None`` (default) leaves them free:
        a PWA system may have unstable modes (subsystem 1 of (3.22) has a
        root of modulus 1.03).

    Attributes
    ----------
    theta_ : ndarray of shape (n_models, na + nb * n_u + 1)
        Row ``m``: parameters of submodel ``m``, ``y(t+1) = phi(t)^T theta_[m]``.
    fit_ : SwitchedFit or None
        Result of the first step (``None`` for :meth:`from_parts`).
    classifier_ : Classifier
        The fitted mode classifier ``sigma = h(x)`` or ``h(x~)``.
    labels_ : ndarray of int or None
        Mode of every training regressor (of those whose target is within
        ``output_limits``): ``argmin_j |e_j(t)|`` (section 3.4) with
        ``refinement="none"``, those labels cleaned (:func:`~pwaopt.classifiers.cost_sensitive_labels`)
        with ``"cost-sensitive"``, the refined partition's region otherwise.
    joint_ : JointResult or None
        The kept run of the joint refinement (``None`` without it, after
        :meth:`from_parts` or :meth:`load`).
    divergence_bound_ : float or None
        A free run is declared diverged beyond this ``|y|``: 1e3 times the
        largest ``|y|`` of the training outputs (pwaopt's divergence rule,
        :func:`pwaopt._validation.divergence_bound`); ``None`` when unknown
        (then 1e3 times the largest of 1 and the free run's initial ``|y|`` is used).
    n_u_ : int
        Number of inputs seen in ``fit``.
    n_iter_ : int
        Sweeps of the first-step method.
    safe_margin_ : float or None
        The Schur-stability margin the free-run guard imposed (module
        docstring), ``None`` when the guard did not change the model (and
        after :meth:`from_parts` or :meth:`load`).

    Examples
    --------
    >>> plant = po.models.get("nl2")
    >>> u = po.signals.uniform(4001, -2.2, 2.2, random_state=0)
    >>> m = po.PWARX(n_models=4, na=2, nb=2, random_state=0).fit(u, plant.simulate(u))
    >>> u_test = po.signals.input_3_26(300)
    >>> m.score(u_test, plant.simulate(u_test), kind="simulation")   # free-run Fit (3.34), in %
    """

    fitted_by = "call fit(u, y), PWARX.load(path) or PWARX.from_parts(...)"

    def __init__(
        self,
        n_models: int = 4,
        na: int = 2,
        nb: int = 2,
        method: str | Method = "lhm",
        classifier: str | Classifier = DEFAULT_CLASSIFIER,
        regressor: str = "standard",
        method_options: Mapping[str, Any] | None = None,
        classifier_options: Mapping[str, Any] | None = None,
        random_state: Any = None,
        output_limits: tuple[float | None, float | None] | None = None,
        refinement: str = "joint",
        refinement_options: Mapping[str, Any] | None = None,
        stable_margin: float | None = None,
    ) -> None:
        self.n_models = n_models
        self.na = na
        self.nb = nb
        self.method = method
        self.classifier = classifier
        self.regressor = regressor
        self.method_options = method_options
        self.classifier_options = classifier_options
        self.random_state = random_state
        self.output_limits = output_limits
        self.refinement = refinement
        self.refinement_options = refinement_options
        self.stable_margin = stable_margin

    # ------------------------------------------------------------------ checks
    def _check_params(self) -> None:
        check_pwarx_params(self)

    def _make_classifier(self, seed: int) -> Classifier:
        return make_classifier(self.classifier, self.classifier_options, seed)

    # --------------------------------------------------------------------- fit
    def fit(self, u: Any, y: Any) -> PWARX:
        """Identify the PWARX model from an input-output record (sections 3.3-3.4).

        Parameters
        ----------
        u : array_like of shape (T,) or (T, n_u)
            Input record, time along axis 0.
        y : array_like of shape (T,) or (T, 1)
            Output record (single output).

        Returns
        -------
        self

        Raises
        ------
        DataError
            On NaN/inf, mismatched lengths, several outputs, or fewer
            regressors than parameters per model.
        ValueError, TypeError
            On bad parameters (unknown method or classifier, negative orders,
            ...).

        Warns
        -----
        ConvergenceWarning
            From the first-step method or the classifier when they stop at
            their iteration limit.
        UserWarning
            When measured targets lie strictly beyond ``output_limits``: a
            saturated output reads at its limit, so such a limit is likely
            declared wrong (the targets are still treated as censored).
        """
        self._check_params()
        layout = regressor_layout(self.na, self.nb, 1, self.regressor)
        if layout.nb and as_signal(u, "u").shape[1] < 1:
            raise DataError(f"u must have at least one input column (nb = {layout.nb}), got shape {np.shape(u)}")
        reg = arx_regressors(u, y, layout.na, layout.nb)
        n_u = (reg.X.shape[1] - layout.na) // layout.nb if layout.nb else as_signal(u, "u").shape[1]
        layout = regressor_layout(layout.na, layout.nb, n_u, self.regressor)
        lo, hi = self.limits
        inside = (reg.Y > lo) & (reg.Y < hi)  # censored targets (at a limit) are left out
        _warn_beyond_limits(reg.Y, lo, hi, self.output_limits)
        X, Y = reg.X[inside], reg.Y[inside]
        Phi = add_constant(X)
        n_rows, d = Phi.shape
        if n_rows < d:
            if not inside.all():
                raise DataError(
                    f"only {n_rows} of {inside.size} targets lie strictly inside output_limits="
                    f"{self.output_limits} (the others are censored and left out), but each model has "
                    f"{d} parameters: need at least {d} targets inside the limits"
                )
            raise DataError(
                f"u and y give {n_rows} regressors but each model has {d} parameters: "
                f"need at least {d + first_index(layout.na, layout.nb) + 1} samples"
            )
        if inside.all():
            check_samples_per_model(n_rows, self.n_models, d, what="u and y",
                                    startup=first_index(layout.na, layout.nb) + 1)
        else:  # censored targets: the rows inside the limits count, and no record length follows from them
            check_samples_per_model(n_rows, self.n_models, d, what=f"the targets strictly inside output_limits="
                                    f"{self.output_limits} ({n_rows} of {inside.size})")
        Xc = X[:, layout.classifier_index]
        if Xc.shape[1] == 0:
            raise ValueError(
                f"the modified regressor is empty for na={layout.na}, nb={layout.nb}: "
                "use regressor='standard' or larger orders"
            )
        rng = as_generator(self.random_state)
        seed_method, seed_clf = (int(s) for s in rng.integers(0, 2**31 - 1, size=2))
        method = as_method(self.method, self.method_options)
        fit = _first_step(method, Phi, Y, self.n_models, seed_method, last=self.refinement == "none")
        joint: JointResult | None = None

        def run_joint(margin: float | None) -> JointResult:
            return joint_identify(
                Phi, Y, Xc, fit.theta, lambda: self._make_classifier(seed_clf), na=layout.na,
                stable_margin=margin, random_state=seed_clf, **dict(self.refinement_options or {}),
            )[0]

        if self.refinement in ("none", "cost-sensitive"):
            theta = np.array(fit.theta, dtype=float)
            if self.refinement == "cost-sensitive":
                labels, weight = _classifiers.cost_sensitive_labels(Xc, Y[:, None] - Phi @ theta.T)
            else:
                labels, weight = fit.labels(Phi, Y), None
            clf = self._make_classifier(seed_clf).fit(Xc, labels, n_classes=self.n_models, sample_weight=weight)
        else:
            joint = run_joint(self.stable_margin)
            theta, labels, clf = joint.theta, joint.labels, joint.classifier
        self.safe_margin_ = None
        logger.debug(
            "PWARX fit: %s (%d sweeps, %.3g s), %s classifier on %d samples%s",
            method.name, fit.n_iter, fit.seconds, clf.kind, n_rows,
            "" if joint is None else f", joint refinement from {joint.start!r} ({joint.seconds:.3g} s)",
        )
        self.fit_ = fit
        self.theta_ = theta
        self.labels_ = np.asarray(labels, dtype=np.int64)
        self.classifier_ = clf
        self.joint_ = joint
        self.divergence_bound_ = divergence_bound(reg.Y)
        self.n_u_ = int(n_u)
        self.n_iter_ = int(fit.n_iter)
        self._record_structure()
        if joint is not None and self.stable_margin is None:
            self._guard_free_run(u, y, run_joint)
        return self

    def _guard_free_run(self, u: Any, y: Any, refit: Callable[[float], JointResult]) -> None:
        """The free-run guard of the module docstring; ``refit(margin)`` runs the joint refinement again."""
        err = simulation_cost(self, u, y)
        if np.isfinite(err):
            return
        kept = (self.theta_, self.labels_, self.classifier_, self.joint_)
        safe = refit(SAFE_MARGIN)
        self.theta_, self.labels_, self.classifier_, self.joint_ = (
            safe.theta, np.asarray(safe.labels, dtype=np.int64), safe.classifier, safe)
        safe_err = simulation_cost(self, u, y)
        if safe_err < err:
            self.safe_margin_ = SAFE_MARGIN
            logger.info("PWARX fit: the free run of the estimation record diverged; refitted with every submodel "
                        "Schur-stable (margin %g), free-run MSE %.4g", SAFE_MARGIN, safe_err)
        else:
            self.theta_, self.labels_, self.classifier_, self.joint_ = kept
        if not np.isfinite(min(err, safe_err)):
            warnings.warn(
                f"the identified model's free run diverges on its own estimation record, also with every submodel "
                f"Schur-stable (margin {SAFE_MARGIN}): it predicts one step ahead but does not simulate; try other "
                "orders or fewer models (pwaopt.select_order(..., criterion='simulation'))",
                DivergenceWarning, stacklevel=3,
            )

    @classmethod
    def from_parts(
        cls,
        theta: Any,
        classifier: Classifier | tuple[Any, Any] | None,
        na: int,
        nb: int,
        regressor: str = "standard",
        *,
        n_u: int = 1,
        method: str | Method = "lhm",
        random_state: Any = None,
        output_limits: tuple[float | None, float | None] | None = None,
        divergence_bound: float | None = None,
    ) -> PWARX:
        """A fitted model from known parameters and a known partition.

        Parameters
        ----------
        theta : array_like of shape (N, na + nb * n_u + 1)
            Submodel parameters, rows as :attr:`theta_`.
        classifier : Classifier, (W, b) or None
            A fitted classifier on the classifier input (x or x~) with
            ``n_classes_ == N``; or the affine scores ``s(x) = W x + b``
            (``W`` of shape (N, n_classifier), ``b`` of shape (N,)), kept as a
            ``"logistic"`` classifier; ``None`` only when N = 1.
        na, nb : int
            Orders of x(t).
        regressor : {"standard", "modified"}, default "standard"
            Classifier input: x(t) (Classifier I) or x~(t) without u(t)
            (Classifier II); the default is :class:`PWARX`'s own default
            since pwaopt 0.2 (until 2026-12-22 this one was "modified").
        n_u : int, default 1
            Number of inputs.
        method : str or Method, default "lhm"
            Recorded as the model's ``method`` parameter (used by a refit).
        random_state : optional
            Recorded as the model's ``random_state``.
        output_limits : (lo, hi), optional
            Output saturation (see :class:`PWARX`).
        divergence_bound : float, optional
            ``|y|`` beyond which a free run counts as diverged (see
            :attr:`divergence_bound_`); default: unknown, so each free run
            takes 1e3 times the largest of 1 and the ``|y|`` of its initial outputs.

        Returns
        -------
        PWARX
            With ``fit_ = None``, ``labels_ = None`` and ``joint_ = None``.

        Raises
        ------
        DataError
            If the shapes of ``theta`` or the classifier do not match the orders.
        TypeError
            If ``classifier`` is of the wrong kind.
        """
        layout = regressor_layout(na, nb, n_u, regressor)
        th = check_theta(theta, layout)
        n_models = th.shape[0]
        clf = partition_from_parts(classifier, n_models, layout)
        model = cls(
            n_models=n_models, na=layout.na, nb=layout.nb, method=method, classifier=clf.kind,
            regressor=regressor, random_state=random_state, output_limits=output_limits, refinement="none",
        )
        model._check_params()
        model.theta_ = th
        model.classifier_ = clf
        model.fit_ = None
        model.labels_ = None
        model.joint_ = None
        model.safe_margin_ = None
        model.divergence_bound_ = check_divergence_bound(divergence_bound)
        model.n_u_ = layout.n_u
        model.n_iter_ = 0
        model._record_structure()
        return model

    # --------------------------------------------------------------- predict
    def mode(self, x: Any) -> np.ndarray | int:
        """Active submodel sigma = h(.) of classifier-input rows (3.9).

        Parameters
        ----------
        x : array_like of shape (n_classifier,) or (n, n_classifier)
            Classifier inputs: x~(t) for ``regressor="modified"``, x(t) for
            ``"standard"`` (use :meth:`classifier_input` to select them from x(t)).

        Returns
        -------
        int or ndarray of int64, shape (n,)
            Modes numbered from 0.
        """
        self._check_fitted()
        X = as_array(x, "x", ndim=(1, 2))
        single = X.ndim == 1
        X2 = X.reshape(1, -1) if single else X
        n_c = self.regressor_layout.n_classifier
        if X2.shape[1] != n_c:
            raise DataError(
                f"x must have {n_c} columns (the {self.regressor} regressor), got shape {X.shape}"
            )
        m = self.classifier_.predict(X2)
        return int(m[0]) if single else m

    def predict_from_regressors(self, X: Any) -> np.ndarray:
        """One-step predictions ``phi(t)^T theta_h(.)`` of standard regressor rows.

        Parameters
        ----------
        X : array_like of shape (n, n_x)
            Standard regressors x(t) (rows as :func:`pwaopt.arx_regressors` builds them).

        Returns
        -------
        ndarray of shape (n,)
            Predictions of y(t+1); the numpy twin of :meth:`to_casadi`.
        """
        Xc = self.classifier_input(X)
        X = as_array(X, "X", ndim=2)
        modes = self.classifier_.predict(Xc)
        return saturate(np.einsum("ij,ij->i", add_constant(X), self.theta_[modes]), self.limits)

    def _gate(self) -> Callable[[np.ndarray, np.ndarray], float]:
        """The argmax submodel (3.9): ``y(t+1) = phi(t)^T theta_argmax(s)``, saturated to ``output_limits``."""
        theta_x, theta_c = self.theta_[:, :-1], self.theta_[:, -1]
        lo, hi = self.limits

        def argmax_submodel(s: np.ndarray, x: np.ndarray) -> float:
            m = int(np.argmax(s))
            return min(hi, max(lo, float(theta_x[m] @ x + theta_c[m])))

        return argmax_submodel

    # ------------------------------------------------------------------ CasADi
    def to_casadi(self, symbol: str = "SX") -> ca.Function:
        """The whole one-step predictor as ``casadi.Function('pwarx', [x], [y_next, s])``.

        ``s`` is the score vector of the classifier (on x~(t) = x(t) without
        u(t) for Classifier II, so ``s`` does not depend on the u(t) entries
        then), and ``y_next = phi(x)^T theta_argmax(s)`` with the first
        index on ties (saturated to ``output_limits``), exactly as
        :meth:`predict_from_regressors`.

        Parameters
        ----------
        symbol : {"SX", "MX"}, default "SX"

        Returns
        -------
        casadi.Function
            Input ``x`` (n_x, 1), the standard regressor; outputs ``y_next``
            (1, 1) and ``s`` (n_models, 1).
        """
        self._check_fitted()
        return hard_predictor_casadi(self, symbol)

    def classifier_casadi(self, symbol: str = "SX") -> ca.Function:
        """The score vector alone, ``casadi.Function('scores', [x], [s])``, x the standard regressor."""
        self._check_fitted()
        return scores_casadi(self, symbol)

    # --------------------------------------------------------------- persistence
    @classmethod
    def from_dict(cls, doc: Any) -> PWARX:
        """Rebuild a model from :meth:`to_dict` output (checks as :meth:`load`)."""
        return pwarx_from_dict(cls, doc)
