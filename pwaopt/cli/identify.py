"""``pwaopt identify``: fit a PWARX model (thesis chapter 3), optionally choosing its orders."""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from pwaopt.cli.console import busy
from pwaopt.cli.options import int_list, limits_text, parse_limits
from pwaopt.cli.parser import SELECT_SPLIT
from pwaopt.cli.records import (
    Record,
    check_varies,
    command_outputs,
    read_records,
    validation_path,
)
from pwaopt.cli.scores import check_model_size, evaluate

__all__ = ["cmd_identify"]


def _select(args: argparse.Namespace, est: Record, val: Record | None, Ns: list[int], nas: list[int],
            nbs: list[int], params: dict[str, Any]) -> tuple[Any, Record | None]:
    """``identify --select``: choose the orders on DATA alone, test them on data the choice has not seen.

    Returns the saved model (the chosen orders refitted on all of DATA) and
    the test record its Fit is to be reported on (None when the test part
    of DATA was scored here already).
    """
    from sklearn.base import clone

    from pwaopt.exceptions import DataError
    from pwaopt.pwarx.selection import PARTITION_GRID, select_order
    from pwaopt.studies.report import markdown_table

    T = est.n
    if val is None:
        n_test = round(SELECT_SPLIT[2] * T)
        n_choose = round(SELECT_SPLIT[1] * T)
    else:
        n_test = 0
        n_choose = round(0.3 * T)
    n_fit = T - n_test - n_choose
    n0_max = max(max(nas), max(nbs))
    smallest = (min(Ns), min(nas), min(nbs))
    n_u = 1 if est.u.ndim == 1 else est.u.shape[1]
    d_min = smallest[1] + smallest[2] * n_u + 1
    need_fit = max(smallest[1], smallest[2]) + min(Ns) * d_min
    short = []
    if n_fit < need_fit:
        short.append(f"the fitting part has {n_fit} samples, the smallest candidate (N={smallest[0]}, "
                     f"na={smallest[1]}, nb={smallest[2]}) needs {need_fit}")
    for name, n in (("choosing", n_choose), ("test", n_test if val is None else n0_max + 2)):
        if n < n0_max + 2:
            short.append(f"the {name} part has {n} samples, a free run of the largest orders needs {n0_max + 2}")
    if short:
        split = ("60/20/20 %% for fitting, choosing and testing" if val is None
                 else "70/30 %% for fitting and choosing").replace("%%", "%")
        raise DataError(f"--select: {est.label} has {T} samples, too few to split {split}: " + "; ".join(short)
                        + " (give more data, shorter lists, or a --validation record)")
    part = est.part(0, n_fit + n_choose, "fitting and choosing")
    grid = PARTITION_GRID if args.partitions else None
    n_cases = len(Ns) * len(nas) * len(nbs) * (len(grid) if grid else 1)
    splits = " on two splits each" if args.holdout == "both-ends" else ""
    with busy(f"order selection: {n_cases} candidates{splits}"):
        sel = select_order(part.u, part.y, n_models=Ns, na=nas, nb=nbs, criterion=args.criterion, pwarx_grid=grid,
                           val_fraction=n_choose / part.n, holdout=args.holdout, random_state=args.seed,
                           n_jobs=args.jobs, **params)
    cols = ("n_models", "na", "nb", *(("settings",) if grid else ()), "n_params", "fit_estimation", "fit_one_step",
            "fit_simulation", "fit_product", "error")
    n_part = n_fit + n_choose
    scored = (f"candidates fitted on samples 0..{n_fit - 1} of {est.path.name}, scored on samples "
              f"{n_fit}..{n_part - 1}")
    if args.holdout == "both-ends":
        scored += f", and fitted on {n_choose}..{n_part - 1}, scored on 0..{n_choose - 1} (scores averaged)"
    print(f"order selection: {scored} ({sel.kind} Fit chooses; these scores are the selection scores, "
          "biased upward for the chosen row):")
    def cell(row: dict[str, Any], col: str) -> Any:
        if col != "settings":
            return row.get(col)
        return ", ".join(f"{k}={v}" for k, v in row[col].items()) or "as given (--classifier, --refinement)"

    print(markdown_table([{c: cell(r, c) for c in cols} for r in sel.table]))
    for note in sel.notes:
        print(f"note: {note}")
    chosen = sel.model
    print(f"chosen: N={chosen.n_models}, na={chosen.na}, nb={chosen.nb}"
          + (f", classifier={chosen.classifier}, refinement={chosen.refinement}" if grid else ""))
    if val is None:
        test = est.part(T - n_test, T, "test part")
        fitted_on = n_part if args.holdout == "both-ends" else n_fit
        s = evaluate(chosen, test, f"the chosen model (fitted on samples 0..{fitted_on - 1})")
        print(f"Fit on the test part, samples {T - n_test}..{T - 1} (not used to fit or to choose; the model of "
              f"the chosen orders fitted on samples 0..{fitted_on - 1}): {s.text()}")
    with busy(f"refitting N={chosen.n_models}, na={chosen.na}, nb={chosen.nb} on all {T} samples"):
        model = clone(chosen).fit(est.u, est.y)
    print(f"the saved model is the chosen orders refitted on all {T} samples of {est.path.name}"
          + ("" if val is None else "; the validation record played no part in the choice"))
    return model, val


def cmd_identify(args: argparse.Namespace) -> int:
    """Run ``pwaopt identify``; returns the exit code."""
    from pwaopt.plotting import identification_figure
    from pwaopt.pwarx import PWARX
    from pwaopt.pwarx.params import DEFAULT_CLASSIFIER
    from pwaopt.regressors import arx_regressors

    if args.partitions and not args.select:
        raise ValueError("--partitions chooses the partition family and needs --select")
    if args.holdout != "last" and not args.select:
        raise ValueError("--holdout sets how --select scores the candidates and needs --select")
    def given(value: str | None, default: str) -> str:  # an empty value is an error, not the default
        return default if value is None else value

    Ns = int_list(given(args.models, "1,2,4" if args.select else "4"), "-N/--models", 1)
    nas = int_list(given(args.na, "1,2,3" if args.select else "2"), "--na", 0)
    nbs = int_list(given(args.nb, "1,2,3" if args.select else "2"), "--nb", 0)
    if not args.select and max(len(Ns), len(nas), len(nbs)) > 1:
        raise ValueError("lists of N, na or nb need --select (to choose among them)")
    for flag, value in (("--max-memory", args.max_memory), ("--sweeps", args.sweeps)):
        if value is not None and args.method not in ("lgm", "lhm"):
            raise ValueError(f"{flag} bounds the LGM/LHM fit: it does not apply to --method {args.method}")
    limits = parse_limits(args.output_limits, "--output-limits")
    with command_outputs(args, ("-o/--output", args.output),
                         {"DATA.csv": args.data, "the validation file": validation_path(args)}) as outputs:
        n0 = max(max(nas), max(nbs))
        est, val = read_records(args, min_rows=n0 + 3)
        check_varies(est, "identify")
        params: dict[str, Any] = {
            "method": args.method, "classifier": args.classifier or DEFAULT_CLASSIFIER, "regressor": args.regressor,
            "refinement": args.refinement, "output_limits": limits,
            "method_options": {k: v for k, v in (("max_memory", None if args.max_memory is None else
                                                      args.max_memory * 1e9), ("max_iter", args.sweeps))
                               if v is not None} or None,
        }
        start = time.perf_counter()
        if args.select:
            model, val = _select(args, est, val, Ns, nas, nbs, params)
        else:
            n_u = 1 if est.u.ndim == 1 else est.u.shape[1]
            check_model_size(est.n, Ns[0], nas[0], nbs[0], n_u, est.label)
            with busy(f"fitting PWARX N={Ns[0]}, na={nas[0]}, nb={nbs[0]} on {est.n} samples"):
                model = PWARX(n_models=Ns[0], na=nas[0], nb=nbs[0], random_state=args.seed, **params).fit(est.u, est.y)
        seconds = time.perf_counter() - start
        print(f"identified PWARX: N={model.n_models}, na={model.na}, nb={model.nb}, method={model.method}, "
              f"classifier={model.classifier}, regressor={model.regressor}, refinement={model.refinement}"
              + ("" if limits is None else f", output limits {limits_text(limits)}")
              + f" ({seconds:.1f} s, {est.n} samples)")
        s = evaluate(model, est, "the identified model")
        print(f"Fit on the estimation data {est.label}: {s.text()}")
        if val is not None:
            v = evaluate(model, val, "the identified model")
            print(f"Fit on the validation data {val.label}: {v.text()}")
        print(f"(Fit (3.27) and RMS error over t >= max(na, nb) = {model.n_start}; free runs start from the first "
              f"{model.n_start} measured outputs)")
        print("theta (one row per local model: coefficients of x(t), then the affine term):")
        for m, row in enumerate(model.theta_):
            print(f"  mode {m}: " + " ".join(f"{v: .4f}" for v in row))
        outputs.stage_with("-o/--output", model.save)
        if "--figure" in outputs:
            reg = arx_regressors(est.u, est.y, model.na, model.nb)
            modes = np.full(est.n, np.nan)
            modes[reg.t + 1] = model.mode(model.classifier_input(reg.X))
            fig = identification_figure(est.y, [(s.pred, "C0", f"one step ({s.fit_one})"),
                                                (s.sim, "C1--", f"free run ({s.fit_sim})")], modes,
                                        f"PWARX N={model.n_models}, na={model.na}, nb={model.nb}: {est.label}",
                                        args.dt)
            outputs.stage_figure("--figure", fig)
        print("wrote " + ", ".join(str(p) for p in outputs.commit()))
        return 0
