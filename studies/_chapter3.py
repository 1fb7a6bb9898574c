"""Settings and helpers shared by the Chapter 3 studies (PWARX identification).

Every number the thesis states is used as stated.  Choices the thesis leaves
open are made here, once, and repeated in the studies' notes:

* Fit (3.27) is computed on the test record from its sample ``max(na, nb)``
  on, both **one step ahead** (``PWARX.predict``: the regressor uses the
  measured outputs) and in **free run** (``PWARX.simulate`` from the first
  measured outputs).  The thesis's formula is a one-step prediction error
  (y_hat(t+1) from x(t)), but its figures compare output trajectories, so
  both are reported; one-step is the headline.
* Test horizon of the nonlinear systems: :data:`TEST_HORIZON` = 100 samples
  of (3.26)/(3.33)/(3.38) from a zero initial state (the thesis gives none;
  a linear ARX, N = 1, is insensitive to it: one-step Fit changes by under
  1 point between 100 and 1000 samples).
* Classifier: the thesis's "neural network"/"multilayer perceptron" of
  unstated size; here :data:`MLP_OPTIONS`, one tanh hidden layer of 50 units
  trained by L-BFGS for at most 500 iterations (the 2-12-2 network of the
  motor study is used there).  Training stops at the iteration limit on the
  nonlinear examples; the ``ConvergenceWarning`` s are counted in the notes.
* The BLAS thread pool is limited to one thread inside every case: the
  problems are small, and on a loaded machine multithreaded BLAS made the
  MLP training about ten times slower.
* Randomness: every case carries its own seed, ``ctx.seed + i`` for run i,
  which seeds the training input and the identification alike.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from threadpoolctl import threadpool_limits

import pwaopt as po
from pwaopt.exceptions import ConvergenceWarning

__all__ = [
    "MLP_OPTIONS",
    "NL",
    "NonlinearSettings",
    "PWA1",
    "Pwa1Settings",
    "TEST_HORIZON",
    "fit_quiet",
    "plot_outputs",
    "single_thread",
]

#: Test horizon (samples) of the nonlinear systems' test inputs (3.26), (3.33), (3.38).
TEST_HORIZON = 100
#: The mode classifier of the nonlinear and PWA2 studies: "mlp" with these options.
MLP_OPTIONS: dict[str, Any] = {"hidden_layer_sizes": (50,), "max_iter": 500}
#: Shorter training of the quick versions.
MLP_QUICK: dict[str, Any] = {"hidden_layer_sizes": (20,), "max_iter": 100}


@dataclass(frozen=True)
class Pwa1Settings:
    """Section 3.6.1: PWA system 1 (3.18)."""

    #: "The data set consists of 100 noisy data points" (Table 3.3; also used for 3.1, 3.2, 3.4).
    n_samples: int = 100
    #: Noise variances of Table 3.3; eta(t) is an equation error (3.18).
    variances: tuple[float, ...] = (0.01, 0.02, 0.04, 0.06, 0.08, 0.10, 0.12, 0.14)
    #: "For each noise level, we repeat the simulation ten times."
    n_runs: int = 10
    #: Noise variance of the over-parameterised study (Table 3.4, Figs 3.2-3.3).
    overfit_variance: float = 0.01
    #: Input of Table 3.4: "random number between -10 and 10".
    input_range: tuple[float, float] = (-10.0, 10.0)
    #: Thesis orders n_a = 0..3, n_b = 0..4 (pwaopt's na = n_a + 1, nb = n_b + 1).
    thesis_na: tuple[int, ...] = (0, 1, 2, 3)
    thesis_nb: tuple[int, ...] = (0, 1, 2, 3, 4)
    #: Classifier on x(t) (Classifier I: the regions of (3.18) depend on y(t)).
    classifier: str = "mlp"
    #: Seeds averaged in Figs 3.2-3.3 (the thesis shows one realisation).
    n_seeds_maps: int = 5
    #: Random starts of LGM/LHM in the over-parameterised study (Table 3.4, Figs 3.2-3.3), chosen once
    #: for every seed and order: "subsets" (least squares on random subsets of 2d samples, on the data's
    #: scale) instead of the thesis's uniform [0, 1) starts, which for d = 10 parameters all ended in a
    #: poor local minimum in one of five seeds of the static reading (offsets 10 are far outside [0, 1)).
    overfit_init: str = "subsets"
    #: Number of random starts there (po.lgm/po.lhm's default).
    overfit_n_init: int = 10


PWA1 = Pwa1Settings()


@dataclass(frozen=True)
class NonlinearSettings:
    """Sections 3.6.3-3.6.5: nonlinear systems 1-3 approximated by PWARX models."""

    #: "The training set consists of 4000 data."
    n_train: int = 4000
    n_train_quick: int = 600
    #: Runs averaged (independent training inputs and seeds).
    n_seeds: int = 5
    n_seeds_quick: int = 3


NL = NonlinearSettings()


def single_thread(func: Callable[..., Any]) -> Callable[..., Any]:
    """Run ``func`` with the BLAS/OpenMP pools limited to one thread (see module notes)."""

    def wrapped(*args: Any, **kwargs: Any) -> Any:
        with threadpool_limits(limits=1):
            return func(*args, **kwargs)

    wrapped.__name__ = getattr(func, "__name__", "wrapped")
    wrapped.__doc__ = func.__doc__
    return wrapped


def fit_quiet(model: po.PWARX, u: np.ndarray, y: np.ndarray) -> tuple[po.PWARX, float, int]:
    """Fit ``model`` and return it with the wall time and the number of ConvergenceWarnings."""
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ConvergenceWarning)
        model.fit(u, y)
    n_conv = sum(issubclass(w.category, ConvergenceWarning) for w in caught)
    for w in caught:
        if not issubclass(w.category, ConvergenceWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return model, time.perf_counter() - start, n_conv


def nonlinear_data(name: str, seed: int, n_train: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Training record (u uniform in the plant's range, seed ``seed``) and the test record (3.26)."""
    plant = po.models.get(name)
    lo, hi = plant.default_input_range
    u = po.signals.uniform(n_train, lo, hi, random_state=seed)
    y = plant.simulate(u)
    u_test = po.signals.input_3_26(TEST_HORIZON)
    return u, y, u_test, plant.simulate(u_test)


def plot_outputs(
    title: str,
    t: np.ndarray,
    y_true: np.ndarray,
    panels: Sequence[tuple[str, np.ndarray, np.ndarray]],
    *,
    ylabel: str = "y",
) -> Figure:
    """True output (solid) against the one-step (dashed) and free-run (dotted) estimates.

    ``panels`` holds ``(label, one_step, free_run)``, one subplot each.
    """
    n = len(panels)
    fig = Figure(figsize=(8, 1.9 * n + 0.6))
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    for ax, (label, one, free) in zip(axes, panels):
        ax.plot(t, y_true, "k-", lw=1.2, label="true")
        ax.plot(t, one, "r--", lw=1.0, label="estimated, one step")
        if free is not None:
            ax.plot(t, free, "b:", lw=1.0, label="estimated, free run")
        ax.set_ylabel(ylabel)
        ax.set_title(label, fontsize=9)
    axes[0].legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def mean_std(values: Sequence[float]) -> tuple[float, float]:
    """Mean and sample standard deviation (``ddof=1``, as every other std over seeds in the studies).

    Ignores nothing: a non-finite value gives a NaN std (and propagates into
    the mean); a single value has a NaN std (no spread can be estimated).
    """
    arr = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(arr)) or arr.size < 2:
        return float(np.mean(arr)) if arr.size else float("nan"), float("nan")
    return float(arr.mean()), float(arr.std(ddof=1))


# ------------------------------------------------------------------ nonlinear systems 1-3
CLASSIFIER_LABEL = {"standard": "I", "modified": "II"}


@single_thread
def nonlinear_case(args: tuple[str, int, int, int, int, int, tuple[str, ...], dict[str, Any], bool]) -> dict[str, Any]:
    """Identify one PWARX model of a nonlinear system and score it on the test input.

    Classifier II (if asked) reuses Classifier I's first step (the same theta and
    labels) and trains only its own classifier, so the comparison isolates the
    classifier input.
    """
    name, na, nb, n_models, seed, n_train, regressors, mlp, keep = args
    u, y, u_test, y_test = nonlinear_data(name, seed, n_train)
    out: dict[str, Any] = {"seed": seed, "N": n_models, "rows": {}}
    first = po.PWARX(n_models=n_models, na=na, nb=nb, method="lhm", classifier="mlp",
                     regressor=regressors[0], classifier_options=mlp, refinement="none", random_state=seed)
    first, seconds, n_conv = fit_quiet(first, u, y)
    models = {regressors[0]: (first, seconds, n_conv)}
    for reg in regressors[1:]:
        start = time.perf_counter()
        layout = po.pwarx.regressor_layout(na, nb, 1, reg)
        rows = po.arx_regressors(u, y, na, nb).X[:, layout.classifier_index]
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ConvergenceWarning)
            clf = po.classifiers.get("mlp", random_state=seed + 7919, **mlp).fit(
                rows, first.labels_, n_classes=n_models)
        model = po.PWARX.from_parts(first.theta_, clf, na, nb, reg)
        clf_seconds = time.perf_counter() - start
        models[reg] = (model, first.fit_.seconds + clf_seconds, len(caught))
    n0 = first.n_start
    for reg, (model, secs, conv) in models.items():
        one = model.predict(u_test, y_test)
        free = model.simulate(u_test, y_test[:n0])
        out["rows"][reg] = {
            "one_step": model.score(u_test, y_test),
            "free_run": model.score(u_test, y_test, kind="simulation"),
            "train": model.score(u, y),
            "seconds": secs,
            "first_step_seconds": first.fit_.seconds,
            "conv_warnings": conv,
            "traj": (one, free) if keep else None,
        }
    out["y_test"] = y_test if keep else None
    return out


def nonlinear_study(
    ctx: Any,
    *,
    name: str,
    na: int,
    nb: int,
    n_models: Sequence[int],
    regressors: Sequence[str],
    reference: dict[tuple[str, int], float],
    equation: str,
    figure: str,
    decimals: int = 1,
    similar_tol: float | None = None,
) -> Any:
    """Tables 3.5-3.7: Fit of PWARX models of a nonlinear system, mean over seeds.

    Verdicts (spread: the standard deviation over seeds, the thesis's values being single runs):
    one-step Fit at least the thesis's at every N, to half a unit of the thesis's precision
    (``decimals``); Fit increasing with N (paired by seed); with two classifiers and
    ``similar_tol``, ``|Fit I - Fit II| <= similar_tol`` at every N.
    """
    from pwaopt.studies._framework import StudyResult, check, combine, ordering

    Ns = list(n_models)[:2] if ctx.quick else list(n_models)
    n_seeds = NL.n_seeds_quick if ctx.quick else NL.n_seeds
    n_train = NL.n_train_quick if ctx.quick else NL.n_train
    mlp = MLP_QUICK if ctx.quick else MLP_OPTIONS
    cases = [(name, na, nb, N, ctx.seed + i, n_train, tuple(regressors), mlp, i == 0)
             for N in Ns for i in range(n_seeds)]
    results = ctx.map(nonlinear_case, cases)
    table, ref_rows = [], []
    conv_total = 0
    fits: dict[tuple[str, int], np.ndarray] = {}
    for reg in regressors:
        for N in Ns:
            runs = sorted((r for r in results if r["N"] == N), key=lambda r: r["seed"])
            rows = [r["rows"][reg] for r in runs]
            one = [r["one_step"] for r in rows]
            free = [r["free_run"] for r in rows]
            fits[(reg, N)] = np.array(one)
            conv_total += sum(r["conv_warnings"] for r in rows)
            m1, s1 = mean_std(one)
            m2, _ = mean_std(free)
            table.append({
                "classifier": CLASSIFIER_LABEL[reg],
                "N": N,
                "Fit one-step (%)": m1,
                "Fit free-run (%)": m2,
                "Fit one-step min (%)": float(np.min(one)),
                "Fit one-step std": s1,
                "Fit training one-step (%)": float(np.mean([r["train"] for r in rows])),
                "identification seconds": float(np.mean([r["seconds"] for r in rows])),
                "runs": len(rows),
            })
    for (reg, N), value in reference.items():
        ref_rows.append({"classifier": CLASSIFIER_LABEL[reg], "N": N, "Fit one-step (%)": value})
    seeds = f"{n_seeds} seed(s) from {ctx.seed}"
    half_unit = 0.5 * 10.0 ** (-decimals)
    verdicts = [combine(
        "Fit at least the thesis's",
        f"one-step Fit at least the thesis's at every N ({equation})",
        [check(f"{CLASSIFIER_LABEL[reg]} N={N}", f"Fit >= {reference[(reg, N)]}", fits[(reg, N)],
               bound=reference[(reg, N)], sense=">=", tolerance=half_unit, how="one-step Fit (%)")
         for reg in regressors for N in Ns if (reg, N) in reference],
        how=f"one-step Fit (%) on the test input, mean over {seeds} against the thesis's value, tolerance half a "
            f"unit of its precision")]
    if len(Ns) > 1:
        verdicts.append(combine(
            "Fit increases with N", f"the data fit improves as the number of subsystems increases ({equation})",
            [ordering(f"Classifier {CLASSIFIER_LABEL[reg]}", "Fit increases with N",
                      {N: fits[(reg, N)] for N in Ns}, better="higher", tolerance=half_unit, how="one-step Fit (%)")
             for reg in regressors],
            how=f"one-step Fit (%) of consecutive N, paired by seed ({seeds})"))
    if similar_tol is not None and len(regressors) > 1:
        verdicts.append(combine(
            "Classifier I and II similar", f"the model accuracy is similar for both classifiers ({equation})",
            [check(f"N={N}", "|Fit I - Fit II| small", np.abs(fits[(regressors[0], N)] - fits[(regressors[1], N)]),
                   bound=0.0, sense="==", tolerance=similar_tol, how="|one-step Fit I - Fit II|") for N in Ns],
            how=f"|one-step Fit of Classifier I - Classifier II| per seed, mean over {seeds}, at most {similar_tol} "
                "points (the thesis's largest difference in this table, rounded up)"))
    first = [r for r in results if r["rows"][regressors[0]]["traj"] is not None]
    figures = {}
    if first:
        y_test = first[0]["y_test"]
        t = np.arange(y_test.shape[0])
        for reg in regressors:
            panels = []
            for r in first:
                one, free = r["rows"][reg]["traj"]
                panels.append((f"N = {r['N']}, Classifier {CLASSIFIER_LABEL[reg]}: one-step Fit "
                               f"{r['rows'][reg]['one_step']:.1f} %, free run {r['rows'][reg]['free_run']:.1f} %",
                               one, free))
            fname = figure.format(CLASSIFIER_LABEL[reg])
            figures[fname] = plot_outputs(
                f"{equation}: test input (3.26), seed {ctx.seed}", t, y_test, panels)
    notes = [
        f"Plant {name!r} {equation}; training: {n_train} samples, u uniform in "
        f"{po.models.get(name).default_input_range}; test: {TEST_HORIZON} samples of (3.26) from a zero state.",
        f"x(t) with na = {na}, nb = {nb} (thesis n_a = {na - 1}, n_b = {nb - 1}); first step LHM "
        f"(po.lhm defaults: 10 random starts); classifier 'mlp' {mlp}.",
        f"Mean over {n_seeds} run(s), seeds {ctx.seed}..{ctx.seed + n_seeds - 1} (training input and "
        "identification). 'Fit one-step' is the headline compared with the thesis; the thesis does not say "
        "whether its Fit is one-step or free-run, so the free-run Fit is given beside it.",
        f"{conv_total} ConvergenceWarning(s) (LHM at max_iter, or the MLP at its iteration limit): "
        "a PWARX approximation of a nonlinear system has no exact fit, so the iterations stop at their limits.",
    ]
    if len(regressors) > 1:
        notes.append("Classifier II reuses Classifier I's first step (same theta and labels) and trains its "
                     "own MLP on x~(t), so the two rows differ only in the classifier input.")
    return StudyResult(table=table, reference=ref_rows, figures=figures, notes=notes, keys=["classifier", "N"],
                       compare=["Fit one-step (%)"], verdicts=verdicts)


# ------------------------------------------------------------------ PWA system 1 (3.18)
def pwa1_record(seed: int, variance: float, na: int, nb: int, n: int = PWA1.n_samples) -> tuple[np.ndarray, np.ndarray]:
    """A record of (3.18) giving exactly ``n`` regressors for orders ``na``, ``nb``.

    y(0) = 1 (the plant's default), u uniform in [-10, 10] (it does not enter
    (3.18); it fills the over-parameterised regressors of Table 3.4), and
    eta(t) white Gaussian of variance ``variance`` added to y(t+1).  The same
    seed gives the same output record for every order: the first samples are
    dropped so that all orders see the same last ``n`` targets.
    """
    plant = po.models.get("pwa1")
    lag = 5  # the largest max(na, nb) of Table 3.4 (na = 4, nb = 5)
    rng = np.random.default_rng(seed)
    u = rng.uniform(*PWA1.input_range, size=n + lag)
    y = plant.simulate(u, process_noise=float(np.sqrt(variance)), random_state=rng)
    keep = n + max(na, nb, 1)
    return u[-keep:], y[-keep:]


def padded_truth(na: int, nb: int) -> np.ndarray:
    """True parameters of (3.18) in the over-parameterised regressor (zeros for the redundant terms)."""
    theta = np.zeros((2, na + nb + 1))
    theta[:, 0] = [2.0, -1.5]
    theta[:, -1] = 10.0
    return theta


def pwa1_sigma_eps2(model: po.PWARX, u: np.ndarray, y: np.ndarray) -> float:
    """sigma_eps^2 (3.20) on the record, with the samples classified by the model's classifier."""
    reg = po.arx_regressors(u, y, model.na, model.nb)
    modes = model.mode(model.classifier_input(reg.X))
    y_hat = np.einsum("ij,ij->i", po.add_constant(reg.X), model.theta_[modes])
    return po.sigma_eps2(reg.Y, y_hat, modes)


def static_regression(seed: int, variance: float, na: int, nb: int,
                      n: int = PWA1.n_samples) -> tuple[np.ndarray, np.ndarray]:
    """Reading B of (3.18), the static benchmark of Juloski et al. [30]: regressors and targets.

    The scheduling variable (the thesis's y(t)) is white, uniform in [-10, 10], and not fed back:
    ``Y = 2 x + 10`` if ``x < 0``, ``-1.5 x + 10`` otherwise, plus eta of variance ``variance``.
    The over-parameterised rows are ``[x(t), ..., x(t-na+1), u(t), ..., u(t-nb+1)]``.
    """
    rng = np.random.default_rng([seed, 3183])
    lag = 5
    x = rng.uniform(-10.0, 10.0, n + lag)
    u = rng.uniform(*PWA1.input_range, size=n + lag)
    target = np.where(x < 0, 2.0 * x + 10.0, -1.5 * x + 10.0) + np.sqrt(variance) * rng.standard_normal(x.size)
    X = np.column_stack([x[lag - k: lag - k + n] for k in range(na)] + [u[lag - k: lag - k + n] for k in range(nb)])
    return X, target[lag: lag + n]


@single_thread
def pwa1_order_case(args: tuple[str, int, int, int, bool] | tuple[str, int, int, int, bool, str]) -> dict[str, Any]:
    """One over-parameterised fit of (3.18) (Table 3.4, Figs 3.2-3.3), reading A or B."""
    method, na, nb, seed, quick = args[:5]
    reading = args[5] if len(args) > 5 else "dynamic"
    mlp = MLP_QUICK if quick else MLP_OPTIONS
    truth = padded_truth(na, nb)
    if reading == "dynamic":
        u, y = pwa1_record(seed, PWA1.overfit_variance, na, nb)
        model = po.PWARX(n_models=2, na=na, nb=nb, method=method, classifier=PWA1.classifier,
                         method_options={"init": PWA1.overfit_init, "n_init": PWA1.overfit_n_init},
                         regressor="standard", classifier_options=mlp, refinement="none", random_state=seed)
        model, seconds, n_conv = fit_quiet(model, u, y)
        sig = pwa1_sigma_eps2(model, u, y)
        first_seconds = model.fit_.seconds
        theta_hat = model.theta_
    else:
        X, Y = static_regression(seed, PWA1.overfit_variance, na, nb)
        start = time.perf_counter()
        Phi = po.add_constant(X)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ConvergenceWarning)
            fit = po.get_method(method)(Phi, Y, 2, n_init=PWA1.overfit_n_init, init=PWA1.overfit_init,
                                        random_state=seed)
            clf = po.classifiers.get(PWA1.classifier, random_state=seed, **mlp).fit(
                X, fit.labels(Phi, Y), n_classes=2)
        seconds, n_conv, first_seconds = time.perf_counter() - start, len(caught), fit.seconds
        theta_hat = fit.theta
        modes = clf.predict(X)
        sig = po.sigma_eps2(Y, np.einsum("ij,ij->i", Phi, theta_hat[modes]), modes)
    theta = theta_hat[po.match_models(theta_hat, truth)]
    return {"method": method, "na": na, "nb": nb, "seed": seed, "reading": reading, "theta": theta,
            "sigma_eps2": sig, "seconds": seconds, "first_step_seconds": first_seconds, "conv": n_conv}


#: Figs 3.2-3.3: log10 sigma_eps^2 = -2 (the noise variance 0.01) "is considered satisfactory"; a cell
#: counts as satisfactory up to this above it (a factor of 2 in sigma_eps^2).
SIGMA_LOG_TOL = 0.3


def sigma_map_study(ctx: Any, method: str, figure: str) -> Any:
    """Figs 3.2 (LGM) and 3.3 (LHM): log10 sigma_eps^2 over the assumed orders."""
    from pwaopt.studies._framework import StudyResult, check

    tna = PWA1.thesis_na[:2] if ctx.quick else PWA1.thesis_na
    tnb = PWA1.thesis_nb[:2] if ctx.quick else PWA1.thesis_nb
    n_seeds = 3 if ctx.quick else PWA1.n_seeds_maps
    readings = ("dynamic", "static")
    cases = [(method, a + 1, b + 1, ctx.seed + i, ctx.quick, rd)
             for rd in readings for a in tna for b in tnb for i in range(n_seeds)]
    results = ctx.map(pwa1_order_case, cases)
    table = []
    grids = {rd: np.full((len(tna), len(tnb)), np.nan) for rd in readings}
    for ia, a in enumerate(tna):
        for ib, b in enumerate(tnb):
            row: dict[str, Any] = {"n_a (thesis)": a, "n_b (thesis)": b}
            for rd, label in zip(readings, ("A", "B")):
                runs = [r for r in results if r["na"] == a + 1 and r["nb"] == b + 1 and r["reading"] == rd]
                logs = np.log10([r["sigma_eps2"] for r in runs])
                grids[rd][ia, ib] = logs.mean()
                row[f"log10 sigma_eps^2 ({label})"] = float(logs.mean())
                row[f"log10 sigma_eps^2 max ({label})"] = float(logs.max())
                row[f"identification seconds ({label})"] = float(np.mean([r["seconds"] for r in runs]))
            row["runs"] = n_seeds
            table.append(row)
    fig = Figure(figsize=(11, 4))
    axes = fig.subplots(1, 2)
    top = max(-1.0, max(float(np.nanmax(g)) for g in grids.values()))
    for ax, rd, label in zip(axes, readings, ("A: dynamic (3.18)", "B: static [30]")):
        grid = grids[rd]
        im = ax.imshow(grid, origin="lower", cmap="viridis", vmin=-2.5, vmax=top)
        for ia in range(grid.shape[0]):
            for ib in range(grid.shape[1]):
                ax.text(ib, ia, f"{grid[ia, ib]:.2f}", ha="center", va="center", color="w", fontsize=8)
        ax.set_xticks(range(len(tnb)), [str(b) for b in tnb])
        ax.set_yticks(range(len(tna)), [str(a) for a in tna])
        ax.set_xlabel("n_b (thesis numbering)")
        ax.set_ylabel("n_a (thesis numbering)")
        ax.set_title(f"{label}", fontsize=9)
    fig.suptitle(f"log10 sigma_eps^2 (3.20), {method.upper()}, PWA system 1, noise variance 0.01")
    fig.colorbar(im, ax=list(axes))
    worst = {rd: float(np.nanmax(g)) for rd, g in grids.items()}
    claim = ("the LGM estimates are affected slightly by over-estimated n_a, but acceptable (Fig. 3.2)" if method == "lgm"
             else "LHM gives accurate estimates regardless of the assumed orders (Fig. 3.3)")
    verdicts = []
    for rd, label in zip(readings, ("A (the dynamic (3.18))", "B (the static [30])")):
        per_seed = [max(np.log10(r["sigma_eps2"]) for r in results if r["reading"] == rd and r["seed"] == ctx.seed + i)
                    for i in range(n_seeds)]
        verdicts.append(check(
            f"satisfactory at every order ({label[0]})", f"{claim}; reading {label}", per_seed, bound=-2.0,
            sense="<=", tolerance=SIGMA_LOG_TOL,
            how=f"largest log10 sigma_eps^2 (3.20) over the {grid.size} assumed orders per seed, mean over "
                f"{n_seeds} seed(s); -2 is the noise variance"))
    notes = [
        f"PWA system 1 (3.18), {PWA1.n_samples} samples, eta(t) of variance {PWA1.overfit_variance} "
        "(equation error), u uniform in [-10, 10]; regressor [y(t..t-n_a), u(t..t-n_b), 1]; "
        f"first step {method.upper()} ({PWA1.overfit_n_init} random starts, init={PWA1.overfit_init!r}), classifier '{PWA1.classifier}' on x(t) (Classifier I).",
        f"sigma_eps^2 (3.20) on the identification data, samples assigned by the classifier; mean of log10 over "
        f"{n_seeds} seed(s) from {ctx.seed} (the thesis shows one realisation).",
        f"The noise variance is 0.01, so log10 sigma_eps^2 = -2 is the ideal; the worst cell is "
        f"{worst['dynamic']:.2f} in reading A (the dynamic (3.18), plant 'pwa1') and {worst['static']:.2f} in "
        "reading B (the static benchmark of [30]: the scheduling variable uniform in [-10, 10], not fed back; "
        "see table-3-3).",
    ]
    return StudyResult(table=table, figures={figure: fig}, notes=notes, verdicts=verdicts)


@dataclass(frozen=True)
class Pwa2Settings:
    """Section 3.6.2: PWA system 2 (3.22)."""

    #: "A total of 4000 input-output data", u random in [-13, 13], zero initial values.
    n_train: int = 4000
    n_train_quick: int = 1000
    #: Test horizon of (3.23) (the thesis's Fig. 3.4 gives none).
    n_test: int = 200
    #: Noisy case: equation error eta of this variance (the thesis gives no level; section 3.6.1's 0.01).
    noise_variance: float = 0.01
    #: Runs averaged in the table (seeds ctx.seed + i).
    n_seeds: int = 5


PWA2 = Pwa2Settings()


@dataclass(frozen=True)
class MotorSettings:
    """Section 3.7.1: the geared motor with velocity saturation (simulated stand-in 'dc-motor')."""

    #: x(t) = [v(t), u(t)] (3.40): na = nb = 1; two submodels; a 2-12-2 MLP on x(t).
    na: int = 1
    nb: int = 1
    n_models: int = 2
    mlp: tuple[tuple[str, Any], ...] = (("hidden_layer_sizes", (12,)), ("max_iter", 2000))
    #: Seeds averaged (identification random starts; the plant and its inputs are deterministic).
    n_seeds: int = 5


MOTOR = MotorSettings()


@dataclass(frozen=True)
class ArmSettings:
    """Section 3.7.2: the single-link robotic arm with its PD loop (simulated stand-in 'robot-arm')."""

    #: x(t) = [alpha(t), alpha(t-1), u(t), u(t-1)] (3.46), Classifier II on x~(t) (3.48), LHM.
    na: int = 2
    nb: int = 2
    n_models: tuple[int, ...] = (1, 2, 4, 8)
    #: Training: 4000 samples of (3.49); test: 1000 samples of (3.51).
    n_train: int = 4000
    n_test: int = 1000
    n_seeds: int = 5


ARM = ArmSettings()
