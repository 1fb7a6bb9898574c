"""Figs 5.1 and 5.2: the signals of system (5.20) without and with a switch, and the transition model."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

import pwaopt as po
from pwaopt.studies._framework import StudyContext, StudyResult, check, study

#: Samples simulated before the instant studied (the thesis's figures are block diagrams).
_T0 = 6
#: Random inputs checked (seeds ctx.seed + i), and what counts as equal / as different.
_N_SEEDS = 5
_EXACT = 1e-9


def _predictions(seed: int, switch: bool) -> dict:
    """Signals of (5.20) around t = _T0 + 1 for a random input of seed ``seed``, and the three predictions."""
    plant = po.models.get("ss-5.20")
    As, Bs, C = plant.As, plant.Bs, plant.C
    a = [(-A[0, 0], -A[1, 0]) for A in As]  # (a_m1, a_m2) of the canonical form (5.20)
    b = [(B[0, 0], B[1, 0]) for B in Bs]
    rng = np.random.default_rng(seed)
    u = rng.uniform(-1, 1, size=_T0 + 3)
    sigma = np.zeros(_T0 + 3, dtype=int)
    if switch:
        # sigma[k] is the subsystem of the update xi(k+1) = A xi(k) + B u(k): subsystem 1
        # up to k = t - 1, subsystem 2 from k = t, so y(t+1) is the first output after the switch.
        sigma[_T0 + 1:] = 1
    y, xi = po.simulate_switched(As, Bs, C, u, sigma, return_state=True)
    y = y[:, 0]
    t = _T0 + 1  # predict y(t+1) from y(t), y(t-1), u(t), u(t-1)
    m_now, m_before = sigma[t], sigma[t - 1]
    xi2 = float(xi[t, 1])
    xi2_eq = b[m_before][1] * u[t - 1] - a[m_before][1] * y[t - 1]  # (5.27), signals of the previous subsystem
    no_switch = -a[m_now][0] * y[t] - a[m_now][1] * y[t - 1] + b[m_now][0] * u[t] + b[m_now][1] * u[t - 1]
    tm = po.transition_models(As, Bs, C)[(int(m_before), int(m_now))]
    transition = float(tm.predict(np.array([[y[t - 1]], [y[t]]]), np.array([[u[t - 1]], [u[t]]]))[0])
    return {"y": y, "u": u, "sigma": sigma, "t": t, "m_now": int(m_now), "m_before": int(m_before), "xi2": xi2,
            "xi2_eq": xi2_eq, "no_switch": float(no_switch), "transition": transition}


def _signals(ctx: StudyContext, switch: bool, name: str) -> StudyResult:
    runs = [_predictions(ctx.seed + i, switch) for i in range(_N_SEEDS)]
    p = runs[0]
    y, u, sigma, t, m_now = p["y"], p["u"], p["sigma"], p["t"], p["m_now"]
    rows = [
        {"quantity": "xi_2(t) from the state-space simulation", "value": p["xi2"]},
        {"quantity": "xi_2(t) from (5.27)", "value": p["xi2_eq"]},
        {"quantity": "y(t+1) from the state-space simulation", "value": float(y[t + 1])},
        {"quantity": f"y(t+1) from the no-switching model of subsystem {m_now + 1} ({'5.23' if m_now else '5.22'})",
         "value": p["no_switch"]},
        {"quantity": f"y(t+1) from the transition model {(p['m_before'], m_now)} (5.39)", "value": p["transition"]},
    ]
    err_xi = [abs(r["xi2"] - r["xi2_eq"]) for r in runs]
    err_tm = [abs(r["transition"] - r["y"][r["t"] + 1]) for r in runs]
    err_ns = [abs(r["no_switch"] - r["y"][r["t"] + 1]) for r in runs]
    how = f"mean over {_N_SEEDS} random inputs (seeds {ctx.seed}..{ctx.seed + _N_SEEDS - 1})"
    verdicts = [
        check("(5.27) holds", "the second state of the canonical form is xi_2(t) = b_2 u(t-1) - a_2 y(t-1) (5.27)",
              err_xi, bound=0.0, sense="==", tolerance=_EXACT, how=f"|xi_2 simulated - (5.27)|, {how}"),
        check("transition model exact", "y(t+1) follows the transition model (5.24) of the switching sequence "
              f"({'with' if switch else 'without'} a switch)", err_tm, bound=0.0, sense="==", tolerance=_EXACT,
              how=f"|transition-model prediction - simulation|, {how}"),
    ]
    if switch:
        verdicts.append(check("no-switching model wrong at a switch", "at a switch the no-switching model (5.23) "
                              "does not give y(t+1) (Fig. 5.2)", err_ns, bound=1e-6, sense=">=", tolerance=0.0,
                              how=f"|no-switching prediction - simulation|, {how}"))
    else:
        verdicts.append(check("no-switching model exact", "without a switch the no-switching model (5.22) gives "
                              "y(t+1) (Fig. 5.1)", err_ns, bound=0.0, sense="==", tolerance=_EXACT,
                              how=f"|no-switching prediction - simulation|, {how}"))
    fig = Figure(figsize=(7, 3.5))
    ax = fig.add_subplot()
    k = np.arange(len(y))
    ax.step(k, y, where="post", label="y")
    ax.step(k, u, where="post", label="u")
    ax.step(k, sigma + 1, where="post", label="subsystem", ls=":")
    ax.axvline(t + 1, color="0.5", lw=0.8)
    ax.set_xlabel("t")
    ax.legend(fontsize=8)
    ax.set_title(("Switch to subsystem 2 for the update at t" if switch else "Subsystem 1 throughout")
                 + ": system (5.20), section 5.5.1 parameters")
    notes = [
        "Figs 5.1-5.2 are block diagrams of the observable canonical form; this study checks their signal "
        "equations (5.26)-(5.28) on simulations of (5.20) with the section 5.5.1 parameters (the table: the first "
        "seed's input).",
        f"|transition model - simulation| = {max(err_tm):.2e}, |no-switching model - simulation| = "
        f"{min(err_ns):.2e} to {max(err_ns):.2e} over the inputs.",
    ]
    return StudyResult(table=rows, figures={f"{name}.png": fig}, notes=notes, keys=["quantity"], verdicts=verdicts)


@study("fig-5-1", "Signals of subsystem 1 of (5.20) in observable canonical form (Fig. 5.1, (5.26)-(5.28))")
def fig_5_1(ctx: StudyContext) -> StudyResult:
    """No switch: (5.28) equals the no-switching model (5.22)."""
    return _signals(ctx, False, "fig-5-1")


@study("fig-5-2", "Signals when (5.20) switches to subsystem 2 (Fig. 5.2): the transition model (5.24)")
def fig_5_2(ctx: StudyContext) -> StudyResult:
    """A switch from subsystem 1 to 2: only the transition model predicts y(t+1)."""
    return _signals(ctx, True, "fig-5-2")
