"""Polyhedral region estimators by linear programming (``"rlp"``, ``"pairwise"``, ``"polyhedral"``).

Each estimator gives a partition of the regressor space into polyhedra
``{x : H x <= h}`` (:meth:`~pwaopt.classifiers.Classifier.regions`), fitted by
robust linear programs solved by HiGHS (:mod:`pwaopt.classifiers._lp`), with
per-sample misclassification costs (``sample_weight``).

``"rlp"``
    Multicategory robust linear programming (Bennett and Mangasarian 1994),
    the region step of the clustering procedure of Ferrari-Trecate et al.
    (2003, thesis ref. [20]): affine scores ``s_i(x) = w_i^T x + b_i``, region
    ``i`` where ``s_i`` is largest.  One convex polyhedron per mode, but only
    partitions that an argmax of affine functions can draw: every boundary
    is a difference ``s_i - s_j``, so the boundaries are coupled (a junction
    where one boundary ends on a straight other, a "T", is only a limit of
    ever steeper scores).
``"pairwise"``
    One-vs-one separation: for every pair of modes ``(i, j)`` a robust LP
    (Bennett and Mangasarian 1992) gives a hyperplane ``h_ij(x) = 0`` from the
    samples of ``i`` and ``j`` alone, then placed in the middle of the gap
    between them (:mod:`pwaopt.classifiers._margin`), so a mode adjacent to
    several others gets each boundary independently and any partition into convex polyhedra
    separable pair by pair is represented exactly.
``"polyhedral"``
    Pairwise separation of *pieces*: the samples of a mode are split into
    several convex pieces (2-means splits of the piece that loses most
    weighted training error, kept while each split reduces the error by a
    set fraction) and
    pieces of different modes are separated pair by pair, so a mode may be a
    non-convex union of polyhedra (the same dynamics on both sides of a dead
    zone).  ``"pairwise"`` is its special case with one piece per mode.

Scores, gaps and regions
------------------------
For pieces ``p`` (of mode ``m(p)``) and ``q`` of different modes, ``h_pq(z) =
n_pq^T z + o_pq`` is the signed Euclidean distance of the standardised
regressor ``z = (x - mean) / scale`` to their separating hyperplane, positive on
``p``'s side (``h_qp = -h_pq``).  The *core* of a piece, ``{h_pq >= 0 for every
q of another mode}``, is where it wins against every piece of every other
mode; cores of different modes never overlap.  A point in no core lies in a
*gap* (the pairwise hyperplanes leave a cell that no mode wins outright).
Every point, gap or not, is assigned by the decision DAG of Platt et al.
(2000): list the pieces by mode; while the list holds more than one mode,
compare its first and last piece (they are of different modes) by their
hyperplane and drop the loser.  A piece is never dropped inside its core, so
the core rule is kept exactly, and the gaps get a deterministic, documented
assignment.  The paths of the DAG cut the space into disjoint convex cells
(*leaves*, at most ``2^(n_pieces - 1)``, in practice far fewer: only
non-empty cells are kept, found by HiGHS feasibility LPs at fit time, with
their redundant rows removed).  :meth:`PairwiseClassifier.regions` returns,
for every mode, its leaves: a partition of the whole space into polyhedra.

The score of mode ``i`` is ``S_i = max(max_{p in i} sigma_p, max_{l in i}
tau_l)``, with ``sigma_p = min_q h_pq`` (the depth of ``z`` in the core of
``p``) and ``tau_l`` the smallest signed distance to the rows of leaf ``l``:
exactly one leaf has ``tau > 0`` at a point not on a boundary, and no other
mode has a positive ``sigma`` there, so ``argmax_i S_i`` is the DAG's mode.
The scores are centred over the trained modes like every classifier's, and
the CasADi graph is made of ``fmin``/``fmax`` of affine functions, so Method
IV's constraint ``S_s(x) - S_j(x) >= margin`` is available (non-smooth on the
kinks; positive margins keep ``x`` inside the region by about that
standardised distance).

References
----------
K. P. Bennett and O. L. Mangasarian, "Robust linear programming
discrimination of two linearly inseparable sets", *Optimization Methods and
Software* 1 (1992) 23-34.

K. P. Bennett and O. L. Mangasarian, "Multicategory discrimination via linear
programming", *Optimization Methods and Software* 3 (1994) 27-39.

G. Ferrari-Trecate, M. Muselli, D. Liberati and M. Morari, "A clustering
technique for the identification of piecewise affine systems", *Automatica*
39 (2003) 205-217.

J. C. Platt, N. Cristianini and J. Shawe-Taylor, "Large margin DAGs for
multiclass classification", *Advances in Neural Information Processing
Systems* 12 (2000) 547-553.

O. L. Mangasarian, "Multisurface method of pattern separation", *IEEE Trans.
Information Theory* 14 (1968) 801-807 (several hyperplanes per class, the
idea behind several pieces per mode).
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from pwaopt._validation import check_choice, check_int, check_real
from pwaopt.classifiers._decode import decode_pieces
from pwaopt.classifiers._features import FeatureTables, feature_tables, partition_scores
from pwaopt.classifiers._inputs import sklearn_seed
from pwaopt.classifiers._lp import (
    box_rows,
    finish_piece,
    multicategory_rlp,
    sample_costs,
)
from pwaopt.classifiers._pieces import (
    PieceFitter,
    cmax,
    cmin,
    dag_assign,
    dag_leaves,
    piece_pairs,
)
from pwaopt.classifiers.base import Classifier
from pwaopt.classifiers.linear import LinearClassifier

__all__ = [
    "DEFAULT_ALPHA",
    "DEFAULT_MAX_PIECES",
    "DEFAULT_SPLIT_GAIN",
    "PairwiseClassifier",
    "PolyhedralClassifier",
    "RLPClassifier",
]

#: L1 penalty on the hyperplane normals, relative to the cost of one sample's
#: unit margin violation (costs are scaled to mean 1): small enough that a
#: separating solution always wins on separable data, large enough to pick
#: the widest-margin one among them.
DEFAULT_ALPHA: float = 1e-3
#: Largest number of convex pieces per mode of ``"polyhedral"``.
DEFAULT_MAX_PIECES: int = 4
#: A split of a piece is kept when it lowers the weighted training error by at
#: least this fraction of the total weight.
DEFAULT_SPLIT_GAIN: float = 0.005
#: Accepted ``class_weight`` values.
CLASS_WEIGHTS: tuple[Any, ...] = ("balanced", None)
#: Pieces whose 2-means split is tried per round of ``pieces="auto"`` (those most
#: involved in training errors): bounds the fit time on data whose errors are label
#: noise, where no split helps (8 modes, 4000 samples, 10 % wrong labels: 4 s).
_MAX_TRIALS: int = 4


def _check_lp_params(alpha: Any, class_weight: Any) -> None:
    check_real(alpha, "alpha", minimum=0.0)
    if not np.isfinite(alpha):
        raise ValueError(f"alpha must be finite, got {alpha!r}")
    check_choice(class_weight, "class_weight", CLASS_WEIGHTS)


# ===================================================================== RLP
class RLPClassifier(LinearClassifier):
    """Mode classifier by multicategory robust linear programming (Bennett and Mangasarian 1994).

    Finds affine scores ``s_i(z) = w_i^T z + b_i`` of the standardised
    regressor by the LP::

        min  sum_t c_t sum_{j != y_t} e_tj + alpha sum_i ||w_i||_1
        s.t. s_{y_t}(z_t) - s_j(z_t) >= 1 - e_tj,  e_tj >= 0,

    solved by HiGHS through its dual (4000 samples, 8 modes, 4 features: about
    0.7 s).  Region ``i`` is the polyhedron where ``s_i`` is largest
    (:meth:`regions`); on data that such a partition separates, every sample
    is classified correctly.

    Parameters
    ----------
    n_classes : int, optional
        Total number of modes (may instead be given to :meth:`fit`).
    alpha : float, default 1e-3
        L1 penalty on the weights, relative to one sample's unit margin
        violation (costs have mean 1).
    class_weight : {None, "balanced"}, default None
        ``None``: the sample weights as given (the costs of misclassifying
        each sample, the cost-sensitive fit).  ``"balanced"``: the costs of
        each mode are rescaled to the same total, the ``1/m_i`` weighting of
        Bennett and Mangasarian, which rules out the trivial solution
        ``w = 0`` but lets a mode of a few stray samples weigh as much as a
        large one (measured: with 10 % wrong labels on 8 modes, a mode made
        only of wrong labels pulled the accuracy from 94 % to 80 %).
    random_state : int, numpy Generator or None
        Kept for a uniform interface (the LP is deterministic).

    Attributes
    ----------
    See :class:`pwaopt.classifiers.base.Classifier`; ``estimator_`` is None
    (there is no scikit-learn object).

    References
    ----------
    K. P. Bennett and O. L. Mangasarian, "Multicategory discrimination via
    linear programming", *Optimization Methods and Software* 3 (1994) 27-39;
    its use for PWA regions: G. Ferrari-Trecate et al., *Automatica* 39
    (2003) 205-217, section 5 (thesis ref. [20]).
    """

    kind = "rlp"
    _binary_factor = 1.0

    def __init__(
        self,
        n_classes: int | None = None,
        *,
        alpha: float = DEFAULT_ALPHA,
        class_weight: str | None = None,
        random_state: Any = None,
    ) -> None:
        self.n_classes = n_classes
        self.alpha = alpha
        self.class_weight = class_weight
        self.random_state = random_state

    def _check_hyperparameters(self) -> None:
        _check_lp_params(self.alpha, self.class_weight)

    def _fit_estimator(
        self,
        Z: np.ndarray,
        y: np.ndarray,
        present: np.ndarray,
        sample_weight: np.ndarray | None = None,
    ) -> tuple[Any, np.ndarray, np.ndarray]:
        k = np.searchsorted(present, y)
        cost = sample_costs(k, present.size, sample_weight, self.class_weight)
        W, b = multicategory_rlp(Z, k, present.size, cost, float(self.alpha))
        return None, W, b


# ================================================================ pairwise
class PairwiseClassifier(Classifier):
    """Mode classifier by one-vs-one robust LPs between convex pieces of the modes.

    See the module docstring for the scores, the gap rule (decision DAG)
    and the regions.

    Parameters
    ----------
    n_classes : int, optional
        Total number of modes (may instead be given to :meth:`fit`).
    pieces : int or "auto", default 1
        Convex pieces per mode.  An int ``k`` splits the samples of every
        mode into ``k`` pieces by k-means (fewer if it has fewer samples);
        ``"auto"`` starts from one piece per mode and splits (2-means) the
        piece whose samples carry the most weighted training error, keeping a
        split only if it lowers that error by ``split_gain`` of the total
        weight, up to ``max_pieces`` pieces per mode.
    max_pieces : int, default 4
        Largest number of pieces per mode with ``pieces="auto"``.
    split_gain : float, default 0.005
        Least relative decrease of the weighted training error for which
        ``"auto"`` keeps a split.
    alpha : float, default 1e-3
        L1 penalty of every pairwise LP, relative to one sample's unit margin
        violation (the costs of a pair have mean 1).
    class_weight : {None, "balanced"}, default None
        ``None``: the sample weights as given; ``"balanced"``: both pieces of
        a pair carry the same total cost (the ``1/m`` weighting of Bennett
        and Mangasarian 1992).
    random_state : int, numpy Generator or None
        Seed of the k-means splits; same seed, same classifier.

    Attributes
    ----------
    piece_modes_ : ndarray of int, shape (n_pieces,)
        Mode of each piece, non-decreasing (empty for a one-mode classifier).
    pairs_ : ndarray of int, shape (n_pairs, 2)
        The pairs ``(p, q)``, ``p < q``, of pieces of different modes, in the
        order of ``normals_`` (derived from ``piece_modes_``).
    normals_ : ndarray of shape (n_pairs, n_features_in_)
        Unit normals, in standardised coordinates, of the separating
        hyperplanes (zero for a pair that one side wins everywhere).
    offsets_ : ndarray of shape (n_pairs,)
        Their offsets: ``h_pq(z) = normals_[k] @ z + offsets_[k]``.
    leaf_modes_ : ndarray of int, shape (n_leaves,)
        Mode of each leaf (cell of the decision DAG); enumerated on first
        use, not by :meth:`fit` (see ``_set_pieces``).
    leaf_conditions_ : list of ndarray of int, shape (m_l, 2)
        Rows ``(k, s)`` of each leaf: the cell is ``s * h_pairs_[k](z) >= 0``
        for all its rows (redundant rows removed); enumerated with
        ``leaf_modes_``.
    See :class:`pwaopt.classifiers.base.Classifier` for the others;
    ``estimator_`` is None.
    """

    kind = "pairwise"
    is_linear = False
    is_polyhedral = True
    _binary_factor = 1.0
    #: Whether a round of ``pieces="auto"`` keeps the first split that helps instead of the best of its trials.
    _first_improvement: bool = False

    def __init__(
        self,
        n_classes: int | None = None,
        *,
        pieces: int | str = 1,
        max_pieces: int = DEFAULT_MAX_PIECES,
        split_gain: float = DEFAULT_SPLIT_GAIN,
        alpha: float = DEFAULT_ALPHA,
        class_weight: str | None = None,
        random_state: Any = None,
    ) -> None:
        self.n_classes = n_classes
        self.pieces = pieces
        self.max_pieces = max_pieces
        self.split_gain = split_gain
        self.alpha = alpha
        self.class_weight = class_weight
        self.random_state = random_state

    # ----------------------------------------------------------------- checks
    def _check_hyperparameters(self) -> None:
        _check_lp_params(self.alpha, self.class_weight)
        if isinstance(self.pieces, str):
            if self.pieces != "auto":
                raise ValueError(f"pieces must be a positive int or 'auto', got {self.pieces!r}")
        elif isinstance(self.pieces, bool) or not isinstance(self.pieces, numbers.Integral):
            raise TypeError(f"pieces must be a positive int or 'auto', got {type(self.pieces).__name__}")
        else:
            check_int(self.pieces, "pieces", minimum=1)
        check_int(self.max_pieces, "max_pieces", minimum=1)
        check_real(self.split_gain, "split_gain", minimum=0.0)

    # -------------------------------------------------------------------- fit
    def _fit_estimator(
        self,
        Z: np.ndarray,
        y: np.ndarray,
        present: np.ndarray,
        sample_weight: np.ndarray | None = None,
    ) -> tuple[Any, np.ndarray, np.ndarray]:
        self._fit_pieces(self.pieces, Z, y, present, sample_weight)
        return None, np.eye(present.size), np.zeros(present.size)

    def _fit_pieces(
        self, pieces: int | str, Z: np.ndarray, y: np.ndarray, present: np.ndarray, sample_weight: np.ndarray | None
    ) -> None:
        """Fit and store the pieces and hyperplanes with ``pieces`` (an int or ``"auto"``)."""
        K = present.size
        cls = np.searchsorted(present, y)  # 0..K-1
        w = np.ones(y.shape[0]) if sample_weight is None else sample_weight
        seed = sklearn_seed(self.random_state)
        if isinstance(seed, np.random.RandomState):
            seed = int(seed.randint(0, 2**31 - 1))
        fitter = PieceFitter(Z, cls, w, float(self.alpha), self.class_weight, seed)

        if pieces == "auto":
            for c in range(K):
                fitter.add_piece(c, np.flatnonzero(cls == c))
            fitter.fit_pairs()
            self._split_auto(fitter, K)
        else:
            for c in range(K):
                for idx in fitter.kmeans(np.flatnonzero(cls == c), int(pieces)):
                    fitter.add_piece(c, idx)
            fitter.fit_pairs()
        modes, normals, offsets = fitter.export()
        self._set_pieces(present[modes], normals, offsets)

    def _set_pieces(
        self,
        piece_modes: np.ndarray,
        normals: np.ndarray,
        offsets: np.ndarray,
        leaves: tuple[np.ndarray, list[np.ndarray]] | None = None,
    ) -> None:
        """Store the pieces and hyperplanes, and the leaves ``(modes, conditions)`` if known.

        Without ``leaves`` they are enumerated (:func:`dag_leaves`, one HiGHS
        LP per candidate cell and per row) on first use of the scores, the
        CasADi graph, :meth:`regions` or :meth:`to_dict`, never for
        :meth:`predict`: a fit inside a refinement loop that only predicts
        skips them (measured on nonlinear system 1, N = 8: 60 % of the
        partition fits' time).
        """
        self.piece_modes_ = np.asarray(piece_modes, dtype=np.int64)
        self.pairs_ = piece_pairs(self.piece_modes_)
        self.normals_ = normals
        self.offsets_ = offsets
        self._leaves = leaves
        self._tables: FeatureTables | None = None

    @property
    def leaf_modes_(self) -> np.ndarray:
        """Mode of each leaf (enumerated on first use)."""
        return self._fitted_leaves()[0]

    @property
    def leaf_conditions_(self) -> list[np.ndarray]:
        """Irredundant rows ``(pair index, sign)`` of each leaf (enumerated on first use)."""
        return self._fitted_leaves()[1]

    def _fitted_leaves(self) -> tuple[np.ndarray, list[np.ndarray]]:
        if getattr(self, "piece_modes_", None) is None:
            raise AttributeError("leaves exist only on a fitted classifier")
        if self._leaves is None:
            ends, conds = dag_leaves(self.piece_modes_, self.normals_, self.offsets_)
            modes = self.piece_modes_[ends] if ends.size else np.zeros(0, np.int64)
            self._leaves = (modes, conds)
        return self._leaves

    def predict(self, X: Any) -> np.ndarray:
        """Mode of each row of ``X`` (n, n_features_in_) by the decision DAG, int64 (n,).

        The DAG walk (:func:`~pwaopt.classifiers._pieces.dag_assign`) needs no
        leaves and no LP; off the region boundaries (a set of measure zero)
        it equals ``argmax(scores(X))``, the definition of the base class.
        """
        Z = self._standardised(X)
        if self.piece_modes_.size == 0:
            return np.full(Z.shape[0], int(self.present_classes_[0]), dtype=np.int64)
        return self.piece_modes_[dag_assign(self.piece_modes_, self.normals_, self.offsets_, Z)]

    def _split_auto(self, fitter: PieceFitter, K: int) -> None:
        """Greedy splits: each round tries a 2-means split of the ``_MAX_TRIALS`` pieces most
        involved in errors (their own samples misclassified, or other modes' samples they
        take) and keeps the best one if it lowers the weighted training error by
        ``split_gain``; a piece whose split did not help is not tried again."""
        total = float(fitter.w.sum())
        err = fitter.error()
        frozen: set[int] = set()
        while err > 0:
            blame = fitter.piece_errors()
            counts = np.bincount([fitter.mode[p] for p in fitter.alive], minlength=K)
            cands = sorted(
                (
                    p
                    for p in fitter.alive
                    if p not in frozen
                    and blame.get(p, 0.0) > 0
                    and fitter.idx[p].size >= 2
                    and counts[fitter.mode[p]] < int(self.max_pieces)
                ),
                key=lambda q: (-blame[q], q),
            )
            best: tuple[float, int, list[int]] | None = None
            for p in cands[:_MAX_TRIALS]:
                parts = fitter.kmeans(fitter.idx[p], 2)
                if len(parts) < 2:
                    frozen.add(p)
                    continue
                children = fitter.split(p, parts)
                trial = fitter.error()
                fitter.undo_split(p, children)
                if err - trial >= float(self.split_gain) * total and trial < err:
                    if best is None or trial < best[0]:
                        best = (trial, p, children)
                    if self._first_improvement:
                        break
                else:
                    frozen.add(p)
            if best is None:
                break
            err, p, children = best
            fitter.redo_split(p, children)

    def _fit_constant(self, Z: np.ndarray) -> int:
        d = Z.shape[1]
        self._set_pieces(np.zeros(0, np.int64), np.zeros((0, d)), np.zeros(0), (np.zeros(0, np.int64), []))
        return 0

    # --------------------------------------------------------------- features
    def _features(self, Z: np.ndarray) -> np.ndarray:
        if self.piece_modes_.size == 0:
            return np.zeros((Z.shape[0], 0))
        if self._tables is None:  # built once per partition (the scores of the module docstring, vectorised)
            self._tables = feature_tables(self.piece_modes_, self.pairs_, self.leaf_modes_, self.leaf_conditions_)
        return partition_scores(Z @ self.normals_.T + self.offsets_, self._tables)

    def _features_casadi(self, z: Any) -> Any:
        hz = ca.mtimes(ca.DM(self.normals_), z) + ca.DM(self.offsets_)
        terms: list[list[Any]] = [[] for _ in range(self.piece_modes_.size)]
        for k, (p, q) in enumerate(self.pairs_):
            terms[p].append(hz[k])
            terms[q].append(-hz[k])
        modes = np.unique(self.piece_modes_)
        per_mode: list[list[Any]] = [[] for _ in modes]
        for p, t in enumerate(terms):
            per_mode[int(np.searchsorted(modes, self.piece_modes_[p]))].append(cmin(t))
        for m, cond in zip(self.leaf_modes_, self.leaf_conditions_):
            t = [float(sgn) * hz[int(k)] for k, sgn in cond]
            per_mode[int(np.searchsorted(modes, m))].append(cmin(t))
        return ca.vertcat(*[cmax(v) for v in per_mode])

    # ----------------------------------------------------------------- JSON
    def _params_to_json(self) -> dict[str, Any]:
        params = super()._params_to_json()
        if not isinstance(params["pieces"], str):
            params["pieces"] = int(params["pieces"])
        return params

    def _kind_to_dict(self) -> dict[str, Any]:
        return {
            "pieces": [int(m) for m in self.piece_modes_],
            "normals": self.normals_.tolist(),
            "offsets": self.offsets_.tolist(),
            "leaves": [
                {"mode": int(m), "conditions": [[int(k), int(sg)] for k, sg in cond]}
                for m, cond in zip(self.leaf_modes_, self.leaf_conditions_)
            ],
        }

    def _kind_from_dict(self, d: Mapping[str, Any], n_features: int) -> int:
        modes, normals, offsets, leaves = decode_pieces(d, n_features, self.kind)
        self._set_pieces(modes, normals, offsets, leaves)
        return 0 if modes.size == 0 else int(np.unique(modes).size)

    # -------------------------------------------------------------- regions
    def regions(
        self, *, bounds: Any = None, reduce: bool = True
    ) -> list[list[tuple[np.ndarray, np.ndarray]]]:
        """The partition as polyhedra: the leaves (cells of the decision DAG) of every mode.

        Parameters
        ----------
        bounds : (lo, hi), optional
            Box intersected with every leaf (see
            :meth:`pwaopt.classifiers.Classifier.regions`); leaves outside it
            are dropped.
        reduce : bool, default True
            With ``bounds``, remove the rows the box makes redundant and the
            leaves without interior (the leaves' own rows are already
            irredundant).

        Returns
        -------
        list of length n_classes_ of lists of (H, h)
            ``x`` lies in the region of mode ``i`` (where ``predict`` gives
            ``i``) iff ``H @ x <= h`` for one of ``regions()[i]``.  The pieces
            of all modes are disjoint up to their boundaries and cover the
            whole space (or the box).
        """
        self._check_fitted()
        n = self.n_features_in_
        box_x = box_rows(bounds, n)
        out: list[list[tuple[np.ndarray, np.ndarray]]] = [[] for _ in range(self.n_classes_)]
        if self.piece_modes_.size == 0:
            out[int(self.present_classes_[0])] = [(box_x[0].copy(), box_x[1].copy())]
            return out
        # h(x) = normals_ @ ((x - mean) / scale) + offsets_ in the original coordinates
        Nx = self.normals_ / self.scale_
        Ox = self.offsets_ - Nx @ self.mean_
        for m, cond in zip(self.leaf_modes_, self.leaf_conditions_):
            k, sg = cond[:, 0], cond[:, 1].astype(np.float64)
            H = np.vstack([-sg[:, None] * Nx[k], box_x[0]])
            h = np.concatenate([sg * Ox[k], box_x[1]])
            if bounds is not None:
                piece = finish_piece(H, h, self.mean_, self.scale_, reduce)
                if piece is None:
                    continue
                H, h = piece
            out[int(m)].append((H.reshape(-1, n), h))
        return out


class PolyhedralClassifier(PairwiseClassifier):
    """Pairwise separation with several convex pieces per mode (non-convex regions).

    :class:`PairwiseClassifier` with ``pieces="auto"``: each mode is the
    union of up to ``max_pieces`` polyhedra, found by splitting the pieces
    that the pairwise hyperplanes cannot separate.  Same parameters and
    attributes as :class:`PairwiseClassifier`.
    """

    kind = "polyhedral"

    def __init__(
        self,
        n_classes: int | None = None,
        *,
        pieces: int | str = "auto",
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
