"""``pwaopt simulate`` and ``pwaopt predict``: a saved model's free run or one-step prediction on a CSV file."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from pwaopt.cli.options import number_text
from pwaopt.cli.records import check_inputs, command_outputs, default_beside, read_record
from pwaopt.cli.scores import fit_rms, free_run

__all__ = ["cmd_simulate_predict"]


def cmd_simulate_predict(args: argparse.Namespace) -> int:
    """Run ``pwaopt simulate`` or ``pwaopt predict`` (``args.command``); returns the exit code."""
    from pwaopt.io import read_csv, write_csv
    from pwaopt.plotting import response_figure

    simulate = args.command == "simulate"
    out = args.output or default_beside(args.data, f"-{args.command}.csv")
    with command_outputs(args, ("-o/--output", out), {"MODEL.json": args.model, "DATA.csv": args.data}) as outputs:
        from pwaopt.pwarx.model_file import load_model

        model = load_model(args.model)
        n0 = model.n_start
        table = read_csv(args.data, min_rows=n0 + 1)
        y_col = args.y
        if simulate and y_col is None:  # the column y, if the file has one that no --u column takes
            from pwaopt.io import split_columns

            inputs = {table.index(c) for c in split_columns(args.u) if c in table.columns or str(c).isdigit()}
            y_col = "y" if "y" in table.columns and table.index("y") not in inputs else None
        rec, _ = read_record(args.data, args.u, y_col, table=table)
        check_inputs(rec, model, args.model)
        y = rec.y
        if simulate:
            if y is not None:
                if args.y_init is not None:
                    raise ValueError("--y-init is for data without an output column: the free run starts from the "
                                     f"first {n0} measured outputs of {rec.label}")
                y_model = free_run(model, rec.u, y, f"{args.model.name} on {rec.label}")
            else:
                if args.y_init is not None:
                    y0 = np.array([number_text(s, "--y-init") for s in args.y_init.split(",")])
                else:
                    y0 = np.zeros(n0)
                    print(f"note: no output column: the first {n0} outputs are taken as 0 (see --y-init)",
                          file=sys.stderr)
                y_model = model.simulate(rec.u, y0)
            label, kind = "y_simulated", "simulation"
        else:
            y_model = model.predict(rec.u, y)
            label, kind = "y_predicted", "one-step"
        U = np.asarray(rec.u).reshape(len(y_model), -1)
        u_names = [c or f"u{j}" for j, c in enumerate(rec.u_cols)]
        taken = set(u_names)  # the inputs keep their names; the columns named here step aside
        cols: dict[str, Any] = {_free("t", taken): np.arange(len(y_model))}
        cols.update(zip(u_names, U.T))
        if y is not None:
            cols[_free("y", taken)] = y
        cols[_free(label, taken)] = y_model
        title = f"{args.command} of {args.model.name} on {rec.label}"
        if y is not None:
            fit, rms, _ = fit_rms(y[n0:], y_model[n0:])
            print(f"Fit ({kind}, 3.27): {fit} (RMS {rms}) over samples {n0}..{len(y) - 1} of {len(y)}")
            title += f": Fit {fit}"
        outputs.stage_with("-o/--output", lambda p: write_csv(p, cols))
        if "--figure" in outputs:
            fig = response_figure(U, y_model, y, style="C1--" if simulate else "C0", label=label.replace("_", " "),
                                  title=title, dt=args.dt)
            outputs.stage_figure("--figure", fig)
        print("wrote " + ", ".join(str(p) for p in outputs.commit()))
        return 0


def _free(name: str, taken: set[str]) -> str:
    """``name``, with underscores appended until it is not in ``taken`` (which then holds it)."""
    while name in taken:
        name += "_"
    taken.add(name)
    return name
