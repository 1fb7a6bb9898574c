"""``pwaopt refine``: minimise a saved model's free-run simulation error (:mod:`pwaopt.pwarx.refine`)."""

from __future__ import annotations

import argparse

from pwaopt.cli.console import busy
from pwaopt.cli.options import limits_text, parse_limits
from pwaopt.cli.records import (
    check_inputs,
    command_outputs,
    default_beside,
    read_records,
    validation_path,
)
from pwaopt.cli.scores import evaluate

__all__ = ["cmd_refine"]


def cmd_refine(args: argparse.Namespace) -> int:
    """Run ``pwaopt refine``; returns the exit code."""
    from pwaopt.plotting import refinement_figure
    from pwaopt.pwarx.refine import refine
    from pwaopt.pwarx.smooth import SmoothPWARX

    if args.patience is not None and validation_path(args) is None:
        raise ValueError("--patience needs a validation record (early stopping is on held-out data)")
    bounds = parse_limits(args.output_bounds, "--output-bounds")
    out = args.output or default_beside(args.model, "-refined.json")
    with command_outputs(args, ("-o/--output", out),
                         {"MODEL.json": args.model, "DATA.csv": args.data, "the validation file": validation_path(args)},
                         {"--hard": args.hard}) as outputs:
        from pwaopt.pwarx.model_file import load_model

        model = load_model(args.model)
        n0 = model.n_start
        est, val = read_records(args, min_rows=n0 + 2)
        check_inputs(est, model, args.model)
        if val is not None:
            check_inputs(val, model, args.model, "--validation-u")
        if args.segments is not None and args.segments > est.n - n0:
            raise ValueError(f"--segments must be at most the {est.n - n0} simulated samples of {args.data.name}, "
                             f"got {args.segments}")
        with busy(f"refining on {est.n} samples (IPOPT, at most {args.max_iter} iterations)"):
            res = refine(model, est.u, est.y, temperature=args.temperature, segments=args.segments, reg=args.reg,
                         output_bounds=bounds, max_iter=args.max_iter, hessian=args.hessian,
                         validation=None if val is None else (val.u, val.y), patience=args.patience,
                         max_work=args.max_work)
        refined, start = res.model, res.start
        hard_before, hard_after = start.to_pwarx(), res.pwarx
        kind = "SmoothPWARX" if isinstance(model, SmoothPWARX) else "PWARX"
        print(f"refined {kind} {args.model.name} (N={refined.n_models}, na={refined.na}, nb={refined.nb}) on "
              f"{args.data.name} ({est.n} samples): temperature {res.temperature:g}, {res.segments} segment(s), "
              f"reg {args.reg:g}, {args.hessian} Hessian" + ("" if bounds is None else
                                                              f", output bounds {limits_text(bounds)}"))
        print(f"IPOPT: {res.status}, {res.iterations} iterations, {res.seconds:.1f} s"
              + (f", stopped early (--patience {args.patience})" if res.stopped_early else ""))
        print(f"cost J: {res.initial_cost:.6g} -> {res.final_cost:.6g}"
              + ("" if res.accepted else " (no improvement: the starting model is kept)"))
        panels = []
        for rec, name in ((est, args.data.name), (val, None if val is None else val.path.name)):
            if rec is None:
                continue
            s0 = evaluate(start, rec, "the starting model")
            s1 = evaluate(refined, rec, "the refined model")
            h0 = evaluate(hard_before, rec, "the starting model's hard limit")
            h1 = evaluate(hard_after, rec, "the refined model's hard limit" + (" (--hard)" if args.hard else ""))
            line = f"free-run RMS on {name}: {s0.rms_sim} -> {s1.rms_sim} (hard limit: {h0.rms_sim} -> {h1.rms_sim})"
            if rec is val:
                chosen = "the start" if res.best_iteration < 0 else f"iterate {res.best_iteration}"
                line += f"; kept {chosen}, the best on it"
            print(line)
            print(f"  refined model on {rec.label}: {s1.text()}")
            print(f"  its hard limit on {rec.label}: {h1.text()}")
            title = ("refinement of " + args.model.name + ": " if not panels else "validation: ") + rec.label
            panels.append((rec.y, [(s0.sim, "C1--", f"free run before (RMS {s0.rms_sim})"),
                                   (s1.sim, "C0", f"free run after (RMS {s1.rms_sim})")], title))
        outputs.stage_with("-o/--output", refined.save)
        if args.hard is not None:
            outputs.stage_with("--hard", hard_after.save)
        if "--figure" in outputs:
            outputs.stage_figure("--figure", refinement_figure(panels, args.dt))
        print("wrote " + ", ".join(str(p) for p in outputs.commit()))
        return 0
