"""``pwaopt control``: closed-loop one-step-ahead (chapter 4) or predictive control of a catalogue plant."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from pwaopt.cli.console import busy
from pwaopt.cli.records import command_outputs, default_beside

__all__ = ["cmd_control"]

#: Method IV's solvers (the others of ``--solver`` are predictive).
ONE_STEP_SOLVERS = ("exact", "ipopt", "qp")
#: The predictive solvers that need polyhedral regions and finite input bounds, and the default of --horizon.
EXACT_PREDICTIVE = ("enumerate", "milp", "miqp")
PREDICTIVE_DEFAULT = "enumerate"


def _check_options(args: argparse.Namespace) -> None:
    """Refuse, before any work, option combinations that do not go together."""
    if args.u_bounds is not None and not args.u_bounds[0] < args.u_bounds[1]:
        raise ValueError(f"--u-bounds needs LO < HI, got {args.u_bounds[0]:g} {args.u_bounds[1]:g}")
    if args.y_bounds is not None and not args.y_bounds[0] < args.y_bounds[1]:
        raise ValueError(f"--y-bounds needs LO < HI, got {args.y_bounds[0]:g} {args.y_bounds[1]:g}")
    if args.horizon is None:
        for flag, value in (("--y-bounds", args.y_bounds), ("--time-limit", args.time_limit),
                            ("--oracle", args.oracle or None), ("--rho", args.rho or None)):
            if value is not None:
                raise ValueError(f"{flag} needs --horizon H (predictive control)")
        if args.solver not in (None, *ONE_STEP_SOLVERS):
            raise ValueError(f"--solver {args.solver} is a predictive solver: give --horizon H, or use one of "
                             f"{', '.join(ONE_STEP_SOLVERS)} for Method IV")
    else:
        if args.horizon > args.max_horizon:
            raise ValueError(f"--horizon {args.horizon} exceeds the limit {args.max_horizon} (the problem grows "
                             "with the horizon): raise it with --max-horizon H")
        if args.solver in ("exact", "qp"):
            raise ValueError(f"--solver {args.solver} is Method IV's; with --horizon use enumerate, milp, miqp, "
                             "ipopt, fatrop or sqp")
        if args.method is not None:
            raise ValueError("--method chooses the mode of one-step-ahead control (Methods I-V); the predictive "
                             "controller of --horizon H has none: drop --method or --horizon")
        solver = args.solver or PREDICTIVE_DEFAULT
        if solver in EXACT_PREDICTIVE and args.u_bounds is None:
            default = " (the default)" if args.solver is None else ""
            raise ValueError(f"--horizon with --solver {solver}{default} needs --u-bounds LO HI (its big-M "
                             "constants and pruning bounds come from finite input bounds), or use --solver ipopt, "
                             "fatrop or sqp")


def _check_model(args: argparse.Namespace, model: Any) -> None:
    """Refuse a model the chosen predictive solver cannot use, naming the options (before any loop runs)."""
    from pwaopt.control._horizon import has_polyhedral_regions

    solver = args.solver or PREDICTIVE_DEFAULT
    if args.horizon is not None and solver in EXACT_PREDICTIVE and not has_polyhedral_regions(model.classifier_):
        kind = getattr(model.classifier_, "kind", type(model.classifier_).__name__)
        raise ValueError(f"--solver {solver} needs a model whose classifier has polyhedral regions; "
                         f"{args.model.name}'s is {kind!r}: use --solver ipopt, fatrop or sqp, or identify the "
                         "model with a polyhedral classifier (--classifier pairwise-select, logistic, ...)")


def _controllers(args: argparse.Namespace, methods: list[str], model: Any, plant: Any,
                 reference: np.ndarray) -> list[tuple[str, str, Any]]:
    """The controllers to run: (key, table label, controller)."""
    from pwaopt.control import OneStepAhead

    u_bounds = None if args.u_bounds is None else tuple(args.u_bounds)
    if args.horizon is None:
        solver = args.solver or "exact"
        return [(method, method + (f" ({solver})" if method == "IV" else ""),
                 OneStepAhead(model, method=method, solver=solver, lam=args.lam, u_bounds=u_bounds,
                              rate_limit=args.rate_limit))
                for method in methods]
    from pwaopt.control import OracleNMPC, PredictiveControl

    solver = args.solver or PREDICTIVE_DEFAULT
    kw = {"lam": args.lam, "rho": args.rho, "u_bounds": u_bounds, "rate_limit": args.rate_limit,
          "y_bounds": None if args.y_bounds is None else tuple(args.y_bounds), "preview": reference,
          "max_horizon": args.max_horizon, "max_memory": args.max_memory * 1e9}
    out = [(f"H{args.horizon}", f"H = {args.horizon} ({solver})",
            PredictiveControl(model, horizon=args.horizon, solver=solver, time_limit=args.time_limit, **kw))]
    if args.oracle:
        out.append(("oracle", f"oracle NMPC, H = {args.horizon}", OracleNMPC(plant, horizon=args.horizon, **kw)))
    return out


def _row(label: str, res: Any) -> dict[str, Any]:
    """The tracking table's row of one run (errors from t = 1: y(0) is not controlled)."""
    return {
        "method": label,
        "steps": len(res.reference),
        "error variance": res.tracking_error_variance(),
        "RMS error": res.rms_error(),
        "max abs error": res.max_abs_error(),
        "max abs u": res.max_abs_input,
        "mode switches": res.n_mode_switches,
        "fallback steps": res.n_infeasible,
        "diverged at": "-" if res.diverged_at is None else res.diverged_at,
        "ms per step": 1e3 * res.mean_step_seconds,
    }


def cmd_control(args: argparse.Namespace) -> int:
    """Run ``pwaopt control``; returns the exit code."""
    from pwaopt._validation import check_limit, format_bytes
    from pwaopt.limits import BYTES_PER_STEP
    from pwaopt.signals import parse_reference, reference_file

    if reference_file(args.reference) is None:
        check_limit(args.steps, args.max_steps,
                    f"--steps {args.steps} (a run of about {format_bytes(args.steps * BYTES_PER_STEP)})",
                    "--max-steps N")
    _check_options(args)
    out = args.output or default_beside(args.model, "-control.csv")
    inputs = {"MODEL.json": args.model, "the --reference file": reference_file(args.reference)}
    with command_outputs(args, ("-o/--output", out), inputs) as outputs:
        methods = [m.strip() for m in (args.method or "IV").split(",") if m.strip()]
        if not methods:
            raise ValueError("--method needs at least one of I, II, III, IV, V")

        from pwaopt import models
        from pwaopt.control.closed_loop import closed_loop
        from pwaopt.io import write_csv
        from pwaopt.plotting import closed_loop_figure
        from pwaopt.pwarx.model_file import load_model
        from pwaopt.studies.report import markdown_table

        model = load_model(args.model, kinds=("pwarx",))
        _check_model(args, model)
        plant = models.get(args.plant)
        if int(model.n_u_) != int(plant.n_u):
            raise ValueError(f"{args.model.name} has {model.n_u_} input(s) but the plant {args.plant} has {plant.n_u}: "
                             "control a plant with the model's inputs")
        reference = parse_reference(args.reference, args.steps)
        rows, runs = [], {}
        for method, label, ctrl in _controllers(args, methods, model, plant, reference):
            with busy(f"closed loop, {label}: {len(reference)} steps"):
                res = closed_loop(plant, ctrl, reference, noise=args.noise, random_state=args.seed,
                                  max_steps=args.max_steps)
            runs[method] = res
            rows.append(_row(label, res))
        print(f"closed loop: plant {args.plant}, model {args.model.name} (N={model.n_models}), "
              f"reference {args.reference}, lambda={args.lam:g}, noise std {args.noise:g}")
        print(markdown_table(rows))
        cols: dict[str, Any] = {"t": np.arange(len(reference)), "reference": reference}
        for method, res in runs.items():
            sfx = "" if len(runs) == 1 else f"_{method}"
            cols[f"y{sfx}"] = res.y
            U = np.asarray(res.u).reshape(len(reference), -1)
            for j in range(U.shape[1]):
                cols[f"u{sfx}" if U.shape[1] == 1 else f"u{j}{sfx}"] = U[:, j]
            cols[f"mode{sfx}"] = res.mode
        outputs.stage_with("-o/--output", lambda p: write_csv(p, cols))
        if "--figure" in outputs:
            kind = "One-step-ahead" if args.horizon is None else f"Predictive (H = {args.horizon})"
            fig = closed_loop_figure(
                reference, [(f"y, {method if args.horizon else 'Method ' + method}", res) for method, res in runs.items()],
                f"{kind} control of {args.plant} with {args.model.name}", args.dt)
            outputs.stage_figure("--figure", fig)
        print("wrote " + ", ".join(str(p) for p in outputs.commit()))
        return 0
