"""Tables 3.1 and 3.2: LGM and LHM iterations on PWA system 1 (3.18), noiseless."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from threadpoolctl import threadpool_limits

import pwaopt as po
from pwaopt.studies._chapter3 import MLP_QUICK, PWA1, fit_quiet, padded_truth, pwa1_record, single_thread
from pwaopt.studies._chapter2 import first_sweep_within
from pwaopt.studies._framework import StudyContext, StudyResult, check, study

COLUMNS = ("a1", "c1", "a2", "c2")
#: Table 3.1 (LGM): iterations 0 (random start) .. 5.
LGM_REFERENCE = [
    (0, 0.2379, 0.6458, 0.1603, 0.8729), (1, 0.8461, 4.0008, -1.0501, 7.3440),
    (2, 1.3524, 6.5457, -1.1828, 7.3801), (3, 1.9027, 9.4943, -1.3921, 9.1214),
    (4, 2.0000, 10.000, -1.4989, 9.9909), (5, 2.0000, 10.000, -1.5000, 10.000),
]
#: Table 3.2 (LHM): iterations 0..3 and 12..14 (the thesis elides 4..11).
LHM_REFERENCE = [
    (0, 0.3663, 0.4435, 0.3663, 0.4435), (1, -0.0393, 3.5572, -0.5944, 4.3440),
    (2, 0.1744, 3.8749, -1.0036, 6.7468), (3, 0.4035, 4.2033, -1.2546, 8.3988),
    (12, 2.0000, 10.000, -1.4995, 9.9965), (13, 2.0000, 10.000, -1.5000, 10.000),
    (14, 2.0000, 10.000, -1.5000, 10.000),
]
#: Sweeps are counted until every parameter is within this of the truth (the thesis's 4 decimals).
TOL = 1e-4
N_SEEDS = (20, 5)
#: Sweeps after which the thesis's tables reach the truth to 4 decimals ("just a few iterations"),
#: and the tolerance of the verdict on the mean sweeps over seeds.
THESIS_SWEEPS = {"lgm": 5, "lhm": 13}
SWEEP_TOL = 2.0


@single_thread
def _sweeps(args: tuple[str, int, int | None]) -> int | None:
    """First sweep within TOL of the truth (None: never): method, seed, n_init (None: the default)."""
    method, seed, n_init = args
    u, y = pwa1_record(seed, 0.0, 1, 0)
    reg = po.arx_regressors(u, y, 1, 0)
    options = {} if n_init is None else {"n_init": n_init}
    fit = po.get_method(method)(po.add_constant(reg.X), reg.Y, 2, record_history=True, random_state=seed, **options)
    return first_sweep_within(fit.theta_history, padded_truth(1, 0), TOL)


def iterations(ctx: StudyContext, method: str, reference: list[tuple[float, ...]], figure: str) -> StudyResult:
    """Table 3.1 / 3.2: parameters after each sweep of one identification of noiseless (3.18)."""
    u, y = pwa1_record(ctx.seed, 0.0, 1, 0)
    model = po.PWARX(n_models=2, na=1, nb=0, method=method, classifier=PWA1.classifier, regressor="standard",
                     method_options={"record_history": True}, classifier_options=MLP_QUICK,
                     refinement="none", random_state=ctx.seed)
    with threadpool_limits(limits=1):
        model, seconds, _ = fit_quiet(model, u, y)
    fit = model.fit_
    truth = padded_truth(1, 0)
    perm = po.match_models(fit.theta, truth)
    last = max(r[0] for r in reference)
    table = []
    for k, th in enumerate(fit.theta_history[: last + 1]):
        t = th[perm]
        table.append({"iteration": k, "a1": t[0, 0], "c1": t[0, 1], "a2": t[1, 0], "c2": t[1, 1]})
    t = fit.theta[perm]
    table.append({"iteration": "final", "sweeps": fit.n_iter, "a1": t[0, 0], "c1": t[0, 1], "a2": t[1, 0],
                  "c2": t[1, 1]})
    table.append({"iteration": "true", "a1": 2.0, "c1": 10.0, "a2": -1.5, "c2": 10.0})
    ref = [{"iteration": r[0], **dict(zip(COLUMNS, r[1:]))} for r in reference]
    ref.append({"iteration": "final", "sweeps": reference[-1][0], **dict(zip(COLUMNS, reference[-1][1:]))})
    n_seeds = N_SEEDS[1] if ctx.quick else N_SEEDS[0]
    sweeps = ctx.map(_sweeps, [(method, ctx.seed + i, 1) for i in range(n_seeds)])
    best = ctx.map(_sweeps, [(method, ctx.seed + i, None) for i in range(n_seeds)])
    ok = [s for s in sweeps if s is not None]
    within = first_sweep_within(fit.theta_history, truth, TOL)
    verdict = check(
        "correct in a few sweeps",
        f"{method.upper()} gives the correct estimates of noiseless (3.18) in just a few iterations "
        f"(Table {'3.1' if method == 'lgm' else '3.2'}: {THESIS_SWEEPS[method]})",
        [np.inf if k is None else k for k in best], bound=THESIS_SWEEPS[method], sense="<=", tolerance=SWEEP_TOL,
        how=f"first sweep after which every parameter is within {TOL:g} of the truth, {method} defaults (best of "
            f"10 random starts), mean over seeds {ctx.seed}..{ctx.seed + n_seeds - 1} (inf if a seed never gets there)")
    notes = [
        f"PWA system 1 (3.18), noiseless, {PWA1.n_samples} samples from y(0) = 1; regressor phi = [y(t), 1] "
        f"(na = 1, nb = 0); {method.upper()} inside PWARX, best of {fit.start_costs.size} random starts in [0, 1) "
        f"by the cost, seed {ctx.seed}; the thesis shows one random start, so row 0 (and the path) differ: only "
        "the final estimates are compared with the thesis's last iteration.",
        f"Best start: max |theta - theta*| = {po.max_parameter_error(fit.theta, truth):.1e} after {fit.n_iter} "
        f"sweeps, within {TOL:g} after sweep {within}; identification (first step and classifier) {seconds:.3f} s, "
        f"first step {fit.seconds:.4f} s.",
        f"Single random starts over {n_seeds} seeds: {len(ok)} reach every parameter within {TOL:g}"
        + (f", after a median of {int(np.median(ok))} and at most {max(ok)} sweeps." if ok else "."),
        "Model 1 is the estimate matched to y(t) in [-10, 0) (slope 2), model 2 to [0, 10] (slope -1.5).",
    ]
    fig = Figure(figsize=(6, 3.5))
    ax = fig.add_subplot()
    hist = fit.theta_history[:, perm].reshape(len(fit.theta_history), -1)
    for j, lab in enumerate(COLUMNS):
        ax.plot(hist[:, j], marker=".", label=lab)
    ax.set_xlabel("sweep")
    ax.set_ylabel("estimate")
    ax.set_title(f"PWA system 1: {method.upper()} sweeps, noiseless")
    ax.legend(fontsize=8)
    return StudyResult(table=table, reference=ref, figures={figure: fig}, notes=notes, keys=["iteration"],
                       compare=list(COLUMNS), compare_rows={"iteration": ["final"]}, verdicts=[verdict])


@study("table-3-1", "LGM iterations on PWA system 1 (3.18), noiseless")
def run(ctx: StudyContext) -> StudyResult:
    """Table 3.1: LGM parameter estimates per sweep."""
    return iterations(ctx, "lgm", LGM_REFERENCE, "table-3-1.png")
