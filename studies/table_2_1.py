"""Tables 2.1 and 2.2: LGM iterations on the switched system (2.54), noiseless and noisy."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

import pwaopt as po
from pwaopt.studies._chapter2 import LABELS, as_row, first_sweep_within, matched, switched_data
from pwaopt.studies._framework import StudyContext, StudyResult, check, study

# Table 2.1 of the thesis (noiseless): iterations 0 (random start) .. 7.
_T21 = [
    [0.6174, 0.7427, 0.9960, 0.9279, 0.0191, 0.3812, 0.6570, 0.0282, 0.0462, 0.8809, 0.4224, 0.4557, 0.8323, 0.1927, 0.6799, 0.9183],
    [-0.5601, -0.8792, 0.6691, 0.3658, -0.3383, -0.1449, 0.4115, 0.1450, -0.7039, -0.5999, 0.2697, 0.6450, -0.3715, -0.4770, 0.3032, -0.0487],
    [-0.6115, -0.9577, 0.7194, 0.3202, -0.5507, -0.1536, 0.2398, 0.3144, -0.6921, -0.5443, 0.4168, 0.7487, -0.5647, -0.7619, 0.2363, 0.0647],
    [-0.5696, -0.9034, 0.8054, 0.2707, -0.6306, -0.1849, 0.1895, 0.3713, -0.5690, -0.4615, 0.4964, 0.6048, -0.5876, -0.7897, 0.2064, 0.0917],
    [-0.5070, -0.8997, 0.8050, 0.2902, -0.6707, -0.2658, 0.1928, 0.3878, -0.4095, -0.3016, 0.5447, 0.3771, -0.5976, -0.8010, 0.2027, 0.0989],
    [-0.5002, -0.9000, 0.7999, 0.3001, -0.7005, -0.2998, 0.1998, 0.4004, -0.3015, -0.2020, 0.5983, 0.2034, -0.5979, -0.7990, 0.2002, 0.0991],
    [-0.5000, -0.9000, 0.8000, 0.3000, -0.7000, -0.3000, 0.2000, 0.4000, -0.3000, -0.2000, 0.6000, 0.2000, -0.6000, -0.8000, 0.2000, 0.1000],
    [-0.5000, -0.9000, 0.8000, 0.3000, -0.7000, -0.3000, 0.2000, 0.4000, -0.3000, -0.2000, 0.6000, 0.2000, -0.6000, -0.8000, 0.2000, 0.1000],
]
# Table 2.2 of the thesis (noise std 0.1): iterations 0 .. 10.
_T22 = [
    [0.8319, 0.7627, 0.7633, 0.7014, 0.5459, 0.4076, 0.2125, 0.6275, 0.8180, 0.1878, 0.1969, 0.2116, 0.1679, 0.6145, 0.6366, 0.7694],
    [-0.5443, -0.7739, 0.6156, 0.3139, -0.6553, -0.6086, 0.2142, 0.4529, 0.5344, -0.1364, 0.4730, -0.1052, 0.7550, -0.5158, 0.2484, -0.7022],
    [-0.4039, -0.7023, 0.7190, 0.2528, -0.7472, -0.5928, 0.2931, 0.5371, 0.1756, -0.1280, 0.4886, 0.0098, -0.6774, -0.6913, 0.2105, 0.1260],
    [-0.3722, -0.7166, 0.7073, 0.3074, -0.8160, -0.4638, 0.2498, 0.5358, -0.1379, -0.1118, 0.5249, 0.0259, -0.5994, -0.8021, 0.2094, 0.0916],
    [-0.4535, -0.8576, 0.7492, 0.3214, -0.7956, -0.3292, 0.2188, 0.4680, -0.1843, -0.1373, 0.5773, 0.0151, -0.6029, -0.7939, 0.2079, 0.0902],
    [-0.4734, -0.8943, 0.7848, 0.2993, -0.7097, -0.3050, 0.2170, 0.3874, -0.3104, -0.1779, 0.5992, 0.1628, -0.5994, -0.7918, 0.2065, 0.0885],
    [-0.4766, -0.8915, 0.7866, 0.2997, -0.7033, -0.3105, 0.2106, 0.3924, -0.3191, -0.1791, 0.6002, 0.1686, -0.5971, -0.7891, 0.2056, 0.0872],
    [-0.4773, -0.8920, 0.7869, 0.2998, -0.7033, -0.3109, 0.2102, 0.3930, -0.3198, -0.1792, 0.6003, 0.1691, -0.5969, -0.7887, 0.2055, 0.0871],
    [-0.4773, -0.8921, 0.7869, 0.2998, -0.7032, -0.3110, 0.2102, 0.3931, -0.3199, -0.1792, 0.6003, 0.1691, -0.5969, -0.7887, 0.2055, 0.0871],
    [-0.4773, -0.8921, 0.7869, 0.2998, -0.7032, -0.3110, 0.2101, 0.3931, -0.3199, -0.1792, 0.6003, 0.1691, -0.5969, -0.7887, 0.2055, 0.0871],
    [-0.4773, -0.8921, 0.7869, 0.2998, -0.7032, -0.3110, 0.2101, 0.3931, -0.3199, -0.1792, 0.6003, 0.1691, -0.5969, -0.7887, 0.2055, 0.0871],
]
#: Seeds of the per-seed statistics (full, quick): each seed draws new data and new random starts.
_N_SEEDS = (30, 5)
#: "Correct" estimates: every parameter within the thesis's 4 decimals of (2.54) (noiseless case).
_EXACT_TOL = 1e-4
#: Table 2.1's claim: the correct estimates "in less than ten iterations".
_MAX_SWEEPS = 9
#: Share of seeds allowed to miss the noiseless claim, and tolerance on the noisy parameter error.
_SHARE_TOL = 0.1
_ERROR_TOL = 0.01


def _single_start(args: tuple[int, float]) -> tuple[int | None, int]:
    """One random start (the thesis's procedure): first sweep within the tolerance, sweeps run."""
    seed, noise = args
    data = switched_data(seed, noise=noise)
    fit = po.lgm(data.Phi, data.Y, 4, n_init=1, record_history=True, random_state=seed)
    tol = _EXACT_TOL if noise == 0 else 0.1
    return first_sweep_within(fit.theta_history, data.theta_true, tol), fit.n_iter


def _default_starts(args: tuple[int, float]) -> tuple[float, int | None]:
    """po.lgm's defaults (best of 10 starts): largest parameter error, first sweep within _EXACT_TOL."""
    seed, noise = args
    data = switched_data(seed, noise=noise)
    fit = po.lgm(data.Phi, data.Y, 4, record_history=True, random_state=seed)
    return po.max_parameter_error(fit.theta, data.theta_true), first_sweep_within(fit.theta_history, data.theta_true,
                                                                                  _EXACT_TOL)


def _iterations(ctx: StudyContext, noise: float, reference: list[list[float]], title: str, figure: str) -> StudyResult:
    data = switched_data(ctx.seed, noise=noise)
    fit = po.lgm(data.Phi, data.Y, 4, record_history=True, random_state=ctx.seed)
    perm = po.match_models(fit.theta, data.theta_true)
    n_show = len(reference)
    table = []
    for k, th in enumerate(fit.theta_history[: max(n_show, 1)]):
        table.append({"iteration": k, **as_row(th[perm])})
    final = matched(fit.theta, data.theta_true)
    table.append({"iteration": "final", "sweeps": fit.n_iter, **as_row(final)})
    table.append({"iteration": "true", **as_row(data.theta_true)})
    ref = [{"iteration": k, **dict(zip(LABELS, row))} for k, row in enumerate(reference)]
    ref.append({"iteration": "final", "sweeps": len(reference) - 1, **dict(zip(LABELS, reference[-1]))})
    n_seeds = _N_SEEDS[1] if ctx.quick else _N_SEEDS[0]
    cases = [(ctx.seed + i, noise) for i in range(n_seeds)]
    stats = ctx.map(_single_start, cases)
    best = ctx.map(_default_starts, cases)
    tol = _EXACT_TOL if noise == 0 else 0.1
    within = [s for s, _ in stats if s is not None]
    errors = np.array([e for e, _ in best])
    thesis_error = po.max_parameter_error(np.reshape(reference[-1], (4, 4)), data.theta_true)
    if noise == 0:
        ok = np.array([k is not None and k <= _MAX_SWEEPS for _, k in best], dtype=float)
        verdict = check(
            "correct in under ten sweeps",
            "LGM gives the correct parameter estimates of (2.54) in less than ten iterations (Table 2.1)",
            ok, bound=1.0, sense=">=", tolerance=_SHARE_TOL, spread="sem",
            how=f"share of seeds on which po.lgm (best of 10 random starts) has every parameter within "
                f"{_EXACT_TOL:g} of the truth after at most {_MAX_SWEEPS} sweeps")
    else:
        verdict = check(
            "good estimates under noise",
            f"LGM gives good estimates at noise std {noise:g} (Table 2.2: largest error of the final estimate "
            f"{thesis_error:.4f})",
            errors, bound=thesis_error, sense="<=", tolerance=_ERROR_TOL,
            how="largest |theta - theta*| of po.lgm (best of 10 random starts) after convergence, mean over seeds")
    notes = [
        f"pwaopt's rows: the best of {len(fit.start_costs)} random starts in [0, 1) chosen by the cost "
        f"(po.lgm defaults), seed {ctx.seed}; the thesis shows one random start, so its iterations are a "
        "different path: only the final estimates are compared with the thesis's last iteration.",
        f"Best start, seed {ctx.seed}: max |theta - theta*| = {po.max_parameter_error(fit.theta, data.theta_true):.2e} "
        f"after {fit.n_iter} sweeps; within {tol:g} after sweep "
        f"{first_sweep_within(fit.theta_history, data.theta_true, tol)}.",
        f"Over {n_seeds} seeds (new data and starts each): largest final error of the default fit "
        f"{errors.mean():.3g} on average (max {errors.max():.3g}); single random starts, the thesis's procedure, "
        f"reach every parameter within {tol:g} on {len(within)} of {n_seeds} seeds"
        + (f" (sweeps needed: median {int(np.median(within))}, max {max(within)})." if within else "."),
        "Estimated models are listed in the order of the true subsystems they match.",
    ]
    fig = Figure(figsize=(7, 4))
    ax = fig.add_subplot()
    hist = fit.theta_history[:, perm].reshape(len(fit.theta_history), -1)
    ax.plot(hist, marker=".")
    ax.set_xlabel("sweep")
    ax.set_ylabel("parameter estimate")
    ax.set_title(title)
    return StudyResult(table=table, reference=ref, figures={figure: fig}, notes=notes, keys=["iteration"],
                       compare=list(LABELS), compare_rows={"iteration": ["final"]}, verdicts=[verdict])


@study("table-2-1", "LGM iterations on the switched system (2.54), noiseless")
def table_2_1(ctx: StudyContext) -> StudyResult:
    """Table 2.1: LGM from random starts on noiseless (2.54), T = 100."""
    return _iterations(ctx, 0.0, _T21, "Table 2.1: LGM sweeps, noiseless", "table-2-1.png")


@study("table-2-2", "LGM iterations on the switched system (2.54), noise std 0.1")
def table_2_2(ctx: StudyContext) -> StudyResult:
    """Table 2.2: LGM from random starts on (2.54) with output noise std 0.1."""
    return _iterations(ctx, 0.1, _T22, "Table 2.2: LGM sweeps, noise std 0.1", "table-2-2.png")
