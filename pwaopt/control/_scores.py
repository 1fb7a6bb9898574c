"""Fast numpy evaluation of a fitted mode classifier's scores, for stepping controllers.

:meth:`pwaopt.classifiers.Classifier.scores` validates its input on every
call, which costs more than the whole control law.  :class:`FastScores`
reads the fitted numbers once (standardisation folded into the first layer)
and evaluates the same scores with a few numpy operations, at one point, at
many points, or along the line ``x0 + u e_k`` of one input coordinate (the
only thing that varies in Method IV with a single input).  At construction
the results are checked against ``classifier.scores``; a classifier of an
unknown kind, or one that disagrees, is evaluated through its own
``scores`` method instead.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from pwaopt.classifiers.mlp import activation

logger = logging.getLogger(__name__)

__all__ = ["FastScores", "LineScores", "margins"]


def margins(S: np.ndarray, margin: float) -> np.ndarray:
    """``M[:, s] = S[:, s] - max_{j != s} S[:, j] - margin`` for scores ``S`` of shape (m, N).

    ``M[:, s] >= 0`` is the Method IV constraint "the classifier picks ``s``
    with at least ``margin``" (section 4.3.4).  With one mode the maximum
    over no other modes is ``-inf`` and every margin is ``+inf``.
    """
    m, n = S.shape
    if n == 1:
        return np.full((m, 1), np.inf)
    rows = np.arange(m)
    first = S.argmax(axis=1)
    top1 = S[rows, first]
    S2 = S.copy()
    S2[rows, first] = -np.inf
    top2 = S2.max(axis=1)
    other = np.where(np.arange(n)[None, :] == first[:, None], top2[:, None], top1[:, None])
    return S - other - margin


class FastScores:
    """Scores of a fitted :class:`pwaopt.classifiers.Classifier` by precomputed numpy passes.

    Parameters
    ----------
    classifier : pwaopt.classifiers.Classifier
        A fitted classifier (``mlp``, ``svm``, ``linear-svm``, ``logistic``;
        other kinds fall back to ``classifier.scores``).
    check_points : ndarray of shape (m, n_features), optional
        Points at which the fast scores are compared with ``classifier.scores``;
        default: 16 points around the training mean.
    """

    def __init__(self, classifier: Any, check_points: np.ndarray | None = None) -> None:
        self.classifier = classifier
        self.n_features = int(classifier.n_features_in_)
        self.n_classes = int(classifier.n_classes_)
        mean = np.asarray(classifier.mean_, dtype=float)
        scale = np.asarray(classifier.scale_, dtype=float)
        self._kind = "generic"
        if getattr(classifier, "is_linear", False):
            W, b = classifier.linear_scores()
            self._W = np.ascontiguousarray(np.asarray(W, dtype=float).T)  # (n, N)
            self._b = np.asarray(b, dtype=float)
            self._kind = "linear"
        elif hasattr(classifier, "hidden_weights_") and hasattr(classifier, "activation_"):
            ws = [np.asarray(w, dtype=float) for w in classifier.hidden_weights_]
            bs = [np.asarray(b, dtype=float) for b in classifier.hidden_biases_]
            out_w = np.asarray(classifier.score_weights_, dtype=float)
            out_b = np.asarray(classifier.score_bias_, dtype=float)
            if ws:
                # fold z = (x - mean) / scale into the first layer
                b0 = bs[0] - (mean / scale) @ ws[0]
                ws[0] = ws[0] / scale[:, None]
                bs[0] = b0
                self._layers = list(zip(ws, bs))
                self._act = str(classifier.activation_)
                self._out = (out_w, out_b)
                self._kind = "mlp"
            else:  # constant classifier: phi(z) = z with zero weights
                self._W = out_w / scale[:, None]
                self._b = out_b - (mean / scale) @ out_w
                self._kind = "linear"
        elif hasattr(classifier, "support_vectors_") and hasattr(classifier, "gamma_"):
            self._mean = mean
            self._scale = scale
            self._sv = np.asarray(classifier.support_vectors_, dtype=float)
            self._gamma = float(classifier.gamma_)
            self._out = (
                np.asarray(classifier.score_weights_, dtype=float),
                np.asarray(classifier.score_bias_, dtype=float),
            )
            self._sv_sq = np.sum(self._sv**2, axis=1)
            self._kind = "svm"
        self._verify(mean, scale, check_points)

    @property
    def kind(self) -> str:
        """``"linear"``, ``"mlp"``, ``"svm"`` or ``"generic"`` (the classifier's own ``scores``)."""
        return self._kind

    def _verify(self, mean: np.ndarray, scale: np.ndarray, pts: np.ndarray | None) -> None:
        if self._kind == "generic":
            return
        if pts is None:
            rng = np.random.default_rng(0)
            pts = mean + scale * rng.standard_normal((16, self.n_features)) * 1.5
        want = np.asarray(self.classifier.scores(pts), dtype=float)
        got = self.scores(pts)
        tol = 1e-8 * (1.0 + np.max(np.abs(want)))
        if got.shape != want.shape or not np.allclose(got, want, rtol=1e-8, atol=tol):
            logger.warning(
                "fast scores of the %s classifier disagree with classifier.scores; "
                "using classifier.scores (slower)",
                type(self.classifier).__name__,
            )
            self._kind = "generic"

    # ------------------------------------------------------------ evaluation
    def scores(self, X: np.ndarray) -> np.ndarray:
        """Scores at the rows of ``X`` (m, n_features) -> (m, n_classes)."""
        kind = self._kind
        if kind == "linear":
            return X @ self._W + self._b
        if kind == "mlp":
            return self._mlp_layers(X, 0)
        if kind == "svm":
            Z = (X - self._mean) / self._scale
            d2 = np.sum(Z**2, axis=1)[:, None] - 2.0 * (Z @ self._sv.T) + self._sv_sq[None, :]
            phi = np.exp(-self._gamma * np.maximum(d2, 0.0))
            return phi @ self._out[0] + self._out[1]
        return np.asarray(self.classifier.scores(X), dtype=float)

    def _mlp_layers(self, h: np.ndarray, first: int) -> np.ndarray:
        """The hidden layers from number ``first`` on, then the output layer."""
        for W, b in self._layers[first:]:
            h = activation(self._act, h @ W + b)
        return h @ self._out[0] + self._out[1]

    def affine(self) -> tuple[np.ndarray, np.ndarray]:
        """``(W, b)`` of linear scores, ``scores(X) = X @ W + b`` with W of shape (n_features, n_classes).

        Raises
        ------
        ValueError
            If the scores are not affine (``kind != "linear"``).
        """
        if self._kind != "linear":
            raise ValueError(f"the scores of a {self._kind!r} classifier are not affine")
        return self._W, self._b

    def scores1(self, x: np.ndarray) -> np.ndarray:
        """Scores at one point ``x`` (n_features,) -> (n_classes,)."""
        if self._kind in ("linear", "mlp"):  # their formulas take a single point as it is
            return self.scores(x)
        return self.scores(x[None, :])[0]

    def predict1(self, x: np.ndarray) -> int:
        """Mode picked at one point: ``argmax`` of the scores (first on ties)."""
        return int(np.argmax(self.scores1(x)))

    def line(self, x0: np.ndarray, index: int) -> LineScores:
        """Scores along ``x0 + u e_index`` as a function of the scalar ``u``."""
        return LineScores(self, x0, index)


class LineScores:
    """Scores of a classifier along one coordinate: ``u -> scores(x0 + u e_k)``.

    The part that does not depend on ``u`` (first layer, distances to the
    support vectors) is computed once.
    """

    def __init__(self, fast: FastScores, x0: np.ndarray, index: int) -> None:
        self._fast = fast
        x0 = np.array(x0, dtype=float)
        x0[index] = 0.0
        self._x0 = x0
        self._k = index
        kind = fast.kind
        if kind == "linear":
            self._s0 = x0 @ fast._W + fast._b
            self._su = fast._W[index].copy()
        elif kind == "mlp":
            W, b = fast._layers[0]
            self._h0 = x0 @ W + b
            self._hu = W[index].copy()
        elif kind == "svm":
            z0 = (x0 - fast._mean) / fast._scale
            zk0 = z0[index]
            rest = np.delete(np.arange(x0.size), index)
            self._d0 = np.sum((z0[rest][None, :] - fast._sv[:, rest]) ** 2, axis=1)
            self._svk = fast._sv[:, index] - zk0
            self._inv_scale = 1.0 / fast._scale[index]

    def at(self, u: np.ndarray) -> np.ndarray:
        """Scores at the scalars ``u`` (m,) -> (m, n_classes)."""
        fast = self._fast
        kind = fast.kind
        if kind == "linear":
            return self._s0[None, :] + u[:, None] * self._su[None, :]
        if kind == "mlp":
            h = activation(fast._act, self._h0[None, :] + u[:, None] * self._hu[None, :])
            return fast._mlp_layers(h, 1)
        if kind == "svm":
            dz = u[:, None] * self._inv_scale - self._svk[None, :]
            phi = np.exp(-fast._gamma * (self._d0[None, :] + dz * dz))
            return phi @ fast._out[0] + fast._out[1]
        X = np.repeat(self._x0[None, :], u.size, axis=0)
        X[:, self._k] = u
        return fast.scores(X)

    def at1(self, u: float) -> np.ndarray:
        """Scores at one scalar ``u`` -> (n_classes,)."""
        fast = self._fast
        kind = fast.kind
        if kind == "linear":
            return self._s0 + u * self._su
        if kind == "mlp":
            return fast._mlp_layers(activation(fast._act, self._h0 + u * self._hu), 1)
        return self.at(np.array([u]))[0]
