"""``"pairwise-select"``: one piece per mode, or several where a held-out split shows a mode is non-convex.

The ``"pairwise"`` partition (one convex polyhedron per mode) cannot draw a
mode that occupies a non-convex union, such as the same dynamics on both
sides of a dead zone; ``"polyhedral"`` (several pieces per mode) can, but
costs more LPs and, on a smooth nonlinear system whose modes are convex
approximations, may split pieces that only fit its training labels.  This
kind fits both on an estimation part of the samples and keeps
``"polyhedral"`` only where it is *clearly* better on the held-out part.

The rule (fixed before any validation run; the weights are the
``sample_weight`` given to :meth:`fit`, i.e. what misclassifying a sample
costs, :func:`pwaopt.classifiers.misclassification_weights` in the joint
refinement):

1. samples ``t`` with ``t % 4 == 3`` (every fourth, in the order given:
   interleaved in time for regressors of one record) are held out, the
   others are the estimation part;
2. ``"pairwise"`` (``pieces=1``) and a *probe* of ``"polyhedral"``
   (``pieces="auto"`` with at most :data:`PROBE_PIECES` pieces per mode,
   each round keeping the first of its split trials, in order of the
   pieces' training errors, that helps, instead of the best; same
   ``split_gain``, ``alpha``, ``class_weight`` and seed) are fitted to the
   estimation part;
3. each one's region cost ``E`` is the weighted share of the held-out
   samples it assigns to a mode other than their label;
4. ``"polyhedral"`` is chosen iff ``E_pairwise - E_polyhedral >= max(0.5
   E_pairwise, 0.01)``: it halves the held-out cost and lowers it by at least
   one percent of the held-out weight; otherwise ``"pairwise"``;
5. the chosen setting is fitted to all samples (``pieces_`` records it;
   ``"auto"`` then with the full ``max_pieces`` and split trials).

The probe keeps the rule cheap where every mode is convex but the labels
interleave (nonlinear system 1, N = 8: the full ``"polyhedral"`` fit as the
candidate made the joint refinement 3.5 times slower, 95.4 s against 27.3 s
in one run, and the rule chose ``"pairwise"`` anyway); a non-convex mode
shows already in its first split.  (The probe replaced the full candidate
after that run and after the dead-zone runs of the ``pwa-regions`` study;
the thresholds of step 4 were not changed.)  Step 3 is skipped, with the
same outcome, when ``E_pairwise < MIN_GAIN``: no candidate could then win.

With fewer than :data:`MIN_HELD_OUT` held-out samples, or a held-out or
estimation part in which a mode has no sample, there is nothing to judge
and ``"pairwise"`` is chosen.

:attr:`SelectedPairwiseClassifier.selected_params_` names the choice as
hyperparameters, so that a loop that refits the partition many times (the
joint refinement, :func:`pwaopt.pwarx.joint.joint_fit`) applies the rule
once and keeps its choice.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pwaopt.classifiers.polyhedral import (
    DEFAULT_ALPHA,
    DEFAULT_MAX_PIECES,
    DEFAULT_SPLIT_GAIN,
    PairwiseClassifier,
)

__all__ = ["HELD_OUT_EVERY", "MIN_GAIN", "MIN_HELD_OUT", "MIN_RATIO", "PROBE_PIECES", "SelectedPairwiseClassifier",
           "choose_pieces"]

#: Every ``HELD_OUT_EVERY``-th sample is held out (rule step 1).
HELD_OUT_EVERY: int = 4
#: ``"polyhedral"`` must lower the held-out cost by this share of the pairwise cost ...
MIN_RATIO: float = 0.5
#: ... and by this share of the held-out weight (rule step 4).
MIN_GAIN: float = 0.01
#: Fewest held-out samples for a choice.
MIN_HELD_OUT: int = 20
#: Largest number of pieces per mode of the rule's probe.
PROBE_PIECES: int = 2


class _Probe(PairwiseClassifier):
    """The rule's cheap ``"polyhedral"`` candidate: each round keeps its first split that helps."""

    _first_improvement = True


def _held_out_cost(clf: PairwiseClassifier, Z: np.ndarray, y: np.ndarray, w: np.ndarray) -> float:
    return float(w[clf.predict(Z) != y].sum() / w.sum())


def choose_pieces(
    template: PairwiseClassifier, X: np.ndarray, y: np.ndarray, n_classes: int, w: np.ndarray | None
) -> tuple[int | str, float, float]:
    """Rule steps 1-4 of the module docstring: ``(pieces, E_pairwise, E_polyhedral)``.

    ``template`` gives the LP settings and the seed; ``X`` holds the rows
    (original coordinates), ``y`` their labels, ``w`` their positive weights
    (None: equal).  The costs are NaN when the rule cannot be applied.
    """
    w = np.ones(y.shape[0]) if w is None else w
    held = np.arange(y.shape[0]) % HELD_OUT_EVERY == HELD_OUT_EVERY - 1
    est = ~held
    modes = np.unique(y)
    if (
        np.count_nonzero(held) < MIN_HELD_OUT
        or modes.size < 2
        or not np.array_equal(np.unique(y[held]), modes)
        or not np.array_equal(np.unique(y[est]), modes)
    ):
        return 1, float("nan"), float("nan")
    params = {**template.get_params(deep=False), "n_classes": None}
    pair = PairwiseClassifier(**{**params, "pieces": 1}).fit(X[est], y[est], n_classes, sample_weight=w[est])
    e_pair = _held_out_cost(pair, X[held], y[held], w[held])
    if e_pair < MIN_GAIN:
        return 1, e_pair, float("nan")
    probe_params = {**params, "pieces": "auto", "max_pieces": min(PROBE_PIECES, int(params["max_pieces"]))}
    probe = _Probe(**probe_params).fit(X[est], y[est], n_classes, sample_weight=w[est])
    e_poly = _held_out_cost(probe, X[held], y[held], w[held])
    better = e_pair - e_poly >= max(MIN_RATIO * e_pair, MIN_GAIN)
    return ("auto" if better else 1), e_pair, e_poly


class SelectedPairwiseClassifier(PairwiseClassifier):
    """Pairwise partition whose pieces per mode are chosen on held-out samples (module docstring).

    Parameters
    ----------
    n_classes : int, optional
    pieces : {"select", 1, "auto"}, default "select"
        ``"select"`` applies the rule of the module docstring at every fit;
        ``1`` or ``"auto"`` fixes the choice (as :attr:`selected_params_`
        gives it), making this kind ``"pairwise"`` or ``"polyhedral"``.
    max_pieces, split_gain, alpha, class_weight, random_state
        As for :class:`pwaopt.classifiers.PairwiseClassifier`.

    Attributes
    ----------
    pieces_ : int or str
        The setting fitted: ``1`` or ``"auto"``.  This and the next two are
        set by ``fit`` only: a classifier read from its JSON form has the
        fitted partition, but not the record of how it was chosen.
    held_out_costs_ : tuple of float
        ``(E_pairwise, E_polyhedral)`` of the rule (NaN when it was not applied).
    selected_params_ : dict
        ``{"pieces": pieces_}``: the choice, as hyperparameters of this kind.
    See :class:`pwaopt.classifiers.PairwiseClassifier` for the others.
    """

    kind = "pairwise-select"

    def __init__(
        self,
        n_classes: int | None = None,
        *,
        pieces: int | str = "select",
        max_pieces: int = DEFAULT_MAX_PIECES,
        split_gain: float = DEFAULT_SPLIT_GAIN,
        alpha: float = DEFAULT_ALPHA,
        class_weight: str | None = None,
        random_state: Any = None,
    ) -> None:
        super().__init__(
            n_classes,
            pieces=pieces,
            max_pieces=max_pieces,
            split_gain=split_gain,
            alpha=alpha,
            class_weight=class_weight,
            random_state=random_state,
        )

    def _check_hyperparameters(self) -> None:
        if self.pieces == "select":
            PairwiseClassifier(pieces=1, max_pieces=self.max_pieces, split_gain=self.split_gain, alpha=self.alpha,
                               class_weight=self.class_weight)._check_hyperparameters()
            return
        if self.pieces not in (1, "auto") or isinstance(self.pieces, bool):
            raise ValueError(f"pieces must be 'select', 1 or 'auto', got {self.pieces!r}")
        super()._check_hyperparameters()

    def _fit_estimator(
        self,
        Z: np.ndarray,
        y: np.ndarray,
        present: np.ndarray,
        sample_weight: np.ndarray | None = None,
    ) -> tuple[Any, np.ndarray, np.ndarray]:
        if self.pieces == "select":
            # Z is already standardised; the template refits standardise it again (a no-op up to rounding)
            pieces, e_pair, e_poly = choose_pieces(self, Z, y, int(present.max()) + 1, sample_weight)
        else:
            pieces, e_pair, e_poly = self.pieces, float("nan"), float("nan")
        self._record(pieces, e_pair, e_poly)
        self._fit_pieces(pieces, Z, y, present, sample_weight)
        return None, np.eye(present.size), np.zeros(present.size)

    def _fit_constant(self, Z: np.ndarray) -> int:
        self._record(1 if self.pieces == "select" else self.pieces, float("nan"), float("nan"))
        return super()._fit_constant(Z)

    def _record(self, pieces: int | str, e_pair: float, e_poly: float) -> None:
        self.pieces_ = pieces
        self.held_out_costs_ = (e_pair, e_poly)
        self.selected_params_ = {"pieces": pieces}
