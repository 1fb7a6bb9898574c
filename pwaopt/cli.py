"""The ``pwaopt`` command line: identify, refine, simulate, predict, control, transition, study, report, demo.

This is the application on top of the library: the one place that imports
the plant catalogue and the studies, prints, and sets process-wide things
(logging, the progress switch, how warnings are shown).  Errors the user
can fix (a missing file or column, a cell that is not a number, too few
rows, malformed JSON, an unknown study or plant, a bad option) are reported
as ONE line on stderr, ``pwaopt COMMAND: error: ...``, with exit code 2,
never as a traceback.  See ``docs/cli.md`` for a tour.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["main", "parse_reference"]

logger = logging.getLogger("pwaopt.cli")

#: Samples drawn in the identification figure (the Fit covers all of them).
_FIGURE_SAMPLES = 300

#: Named references of :mod:`pwaopt.signals` accepted by ``--reference``.
NAMED_REFERENCES = ("3.49", "3.51", "4.15", "4.21", "4.27", "4.28", "4.29")

_REFERENCE_HELP = (
    "desired output: a thesis reference of pwaopt.signals by equation number ("
    + ", ".join(NAMED_REFERENCES)
    + "), 'square:AMP:PERIOD' (levels +-AMP, PERIOD samples), 'sine:AMP:PERIOD', "
    "'const:VALUE', or 'FILE.csv:COLUMN' (a column of a CSV file; its length sets --steps)"
)


# --------------------------------------------------------------------------- parser
def _common() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("output control")
    g.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                   help="log progress messages to stderr")
    g.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                   help="no progress bars and no log messages (warnings and errors still show)")
    return p


def _add_signal_columns(p: argparse.ArgumentParser, *, y_required: bool, u_default: str | None = "u",
                        y_default: str | None = "y") -> None:
    p.add_argument("--u", default=u_default, metavar="COL",
                   help="input column(s), by header name or 0-based position; several as 'u1,u2'"
                   + (f" (default: {u_default})" if u_default else ""))
    p.add_argument("--y", default=y_default, required=y_required and y_default is None, metavar="COL",
                   help="output column" + (f" (default: {y_default})" if y_default else ""))


def _build_parser() -> argparse.ArgumentParser:
    common = _common()
    parser = argparse.ArgumentParser(
        prog="pwaopt",
        parents=[common],
        description="Identification and control of switched and nonlinear systems with PWARX models "
        "(Lai Chow Yin, NUS 2011). Data files are CSV with a header row; models are JSON.",
        epilog="Run 'pwaopt COMMAND --help' for the options of a command; docs/cli.md has a worked session.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    # demo ------------------------------------------------------------------
    demo = sub.add_parser("demo", parents=[common], help="run the main job end to end and save a figure",
                          description="Identify the switched system (2.54) with LGM and LHM and save a figure.")
    demo.add_argument("--out", type=Path, default=Path("pwaopt-demo"), help="output folder (default: pwaopt-demo)")
    demo.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")

    # identify --------------------------------------------------------------
    ide = sub.add_parser(
        "identify", parents=[common], help="fit a PWARX model to input-output data in a CSV file",
        description="Identify a PWARX model in two steps (thesis chapter 3): the N local ARX models by "
        "LGM/LHM, then a classifier of the regressor space.  Prints the one-step and free-run Fit (3.27) "
        "on the data (and on --validation data), saves the model as JSON and a figure as PNG.",
    )
    ide.add_argument("data", type=Path, metavar="DATA.csv", help="estimation data")
    _add_signal_columns(ide, y_required=True)
    ide.add_argument("-N", "--models", default=None, metavar="N",
                     help="number of local models (default: 4); with --select a list (default: 1,2,4)")
    ide.add_argument("--na", default=None,
                     help="output terms y(t)..y(t-na+1) in x(t) (default: 2); with --select a list (default: 1,2,3)")
    ide.add_argument("--nb", default=None,
                     help="input terms u(t)..u(t-nb+1) in x(t) (default: 2); with --select a list (default: 1,2,3)")
    ide.add_argument("--method", default="lhm", help="first step: lhm, lgm or another method (default: lhm)")
    ide.add_argument("--classifier", default="mlp", choices=("mlp", "svm", "linear-svm", "logistic"),
                     help="second step (default: mlp)")
    ide.add_argument("--regressor", default="modified", choices=("modified", "standard"),
                     help="classifier input: 'modified' x~(t) without u(t) (Classifier II, for control "
                     "Method V) or 'standard' x(t) (Classifier I, for Methods I-IV) (default: modified)")
    ide.add_argument("--select", action="store_true",
                     help="choose N, na, nb by validation Fit (pwaopt.pwarx.selection.select_order) over the "
                     "lists given; validation data: --validation, else the last 30%% of DATA")
    ide.add_argument("--criterion", default="one-step", choices=("one-step", "simulation"),
                     help="--select criterion: one-step or free-run validation Fit (default: one-step)")
    ide.add_argument("--validation", type=Path, default=None, metavar="VAL.csv",
                     help="validation data with the same columns")
    ide.add_argument("--output-limits", nargs=2, default=None, metavar=("LO", "HI"),
                     help="known output saturation (e.g. a tank overflowing at 10): predictions and free "
                     "runs are clipped to [LO, HI] and targets at a limit are left out of the fit; "
                     "'none' for no limit on that side, e.g. --output-limits none 10 (default: no limits)")
    ide.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    ide.add_argument("--jobs", type=int, default=1, help="processes for --select (default: 1)")
    ide.add_argument("-o", "--output", type=Path, default=Path("model.json"), metavar="MODEL.json",
                     help="model file to write (default: model.json)")
    ide.add_argument("--figure", type=Path, default=None, metavar="PATH",
                     help="figure to write (default: MODEL.png beside MODEL.json)")

    # refine ----------------------------------------------------------------
    ref = sub.add_parser(
        "refine", parents=[common], help="refine a saved model by minimising its free-run simulation error",
        description="Refine a saved PWARX (or SmoothPWARX) model on DATA by minimising its free-run "
        "simulation error with IPOPT (pwaopt.pwarx.refine: softmax-gated SmoothPWARX at --temperature, "
        "multiple shooting, regularised toward the start).  With --validation every iterate is also "
        "run on that record and the best one on it is kept (early stopping).  Prints IPOPT's status, "
        "the cost and the free-run RMS error before -> after (runs started from the first max(na, nb) "
        "measured outputs, as 'pwaopt simulate' does); writes the refined SmoothPWARX model as JSON, "
        "optionally its hard-limit PWARX (--hard), and a PNG figure.",
    )
    ref.add_argument("model", type=Path, metavar="MODEL.json", help="starting model (PWARX or SmoothPWARX file)")
    ref.add_argument("data", type=Path, metavar="DATA.csv", help="estimation data (the record refined on)")
    _add_signal_columns(ref, y_required=True)
    ref.add_argument("--validation", type=Path, default=None, metavar="VAL.csv",
                     help="held-out data with the same columns: the iterate with the lowest free-run error "
                     "on it is returned (never worse than the start on it)")
    ref.add_argument("--temperature", type=float, default=None, metavar="T",
                     help="softmax temperature > 0 of the gate (default: the model's own for a SmoothPWARX "
                     "file, 1 for a PWARX file); smaller keeps the smooth model closer to its hard limit")
    ref.add_argument("--reg", type=float, default=1e-4, metavar="R",
                     help="weight of ||p - p_start||^2, the pull toward the starting model (default: 1e-4)")
    ref.add_argument("--segments", type=int, default=None, metavar="K",
                     help="multiple-shooting segments, 1 = single shooting (default: about one per 64 samples)")
    ref.add_argument("--max-iter", type=int, default=300, metavar="M", help="IPOPT iteration limit (default: 300)")
    ref.add_argument("--hessian", default="limited-memory", choices=("limited-memory", "exact"),
                     help="IPOPT's L-BFGS approximation or CasADi's exact Hessian (default: limited-memory)")
    ref.add_argument("--output-bounds", nargs=2, default=None, metavar=("LO", "HI"),
                     help="constraints LO <= y_sim(t) <= HI on the simulated outputs; 'none' for no bound "
                     "on that side (default: none)")
    ref.add_argument("--patience", type=int, default=None, metavar="P",
                     help="with --validation: stop after P iterations without a held-out improvement "
                     "(default: run to --max-iter, still returning the best iterate)")
    ref.add_argument("-o", "--output", type=Path, default=None, metavar="OUT.json",
                     help="refined SmoothPWARX model to write (default: MODEL-refined.json beside MODEL)")
    ref.add_argument("--hard", type=Path, default=None, metavar="OUT_HARD.json",
                     help="also write the refined model's hard limit as a PWARX file (for control, "
                     "pwaopt.PWARX.load)")
    ref.add_argument("--figure", type=Path, default=None, metavar="PATH",
                     help="figure to write (default: OUT.png beside OUT.json)")

    # simulate / predict ----------------------------------------------------
    for name, what in (("simulate", "free-run simulation (the model's own outputs feed back)"),
                       ("predict", "one-step-ahead prediction (measured outputs feed the regressor)")):
        sp = sub.add_parser(
            name, parents=[common], help=f"{what.split(' (')[0]} of a saved model on a CSV file",
            description=f"{what[0].upper() + what[1:]} of a saved PWARX or SmoothPWARX model.  Writes a CSV with the "
            "input(s), the measured output (if any) and the model output, and a PNG figure; prints the "
            "Fit (3.27) when the output column is present."
            + (" Without an output column the first max(na, nb) outputs are taken as 0 (or give --y-init)."
               if name == "simulate" else ""),
        )
        sp.add_argument("model", type=Path, metavar="MODEL.json")
        sp.add_argument("data", type=Path, metavar="DATA.csv")
        sp.add_argument("--u", default="u", metavar="COL", help="input column(s) (default: u)")
        sp.add_argument("--y", default=None if name == "simulate" else "y", metavar="COL",
                        help="measured output column (default: y" + (", if the file has it" if name == "simulate"
                                                                   else "") + ")")
        if name == "simulate":
            sp.add_argument("--y-init", default=None, metavar="V1,V2",
                            help="first max(na, nb) outputs, when DATA has no output column")
        sp.add_argument("-o", "--output", type=Path, default=None, metavar="OUT.csv",
                        help=f"CSV to write (default: DATA-{name}.csv beside DATA)")
        sp.add_argument("--figure", type=Path, default=None, metavar="PATH",
                        help="figure to write (default: OUT.png beside OUT.csv)")

    # control ---------------------------------------------------------------
    ctl = sub.add_parser(
        "control", parents=[common], help="closed-loop one-step-ahead control of a catalogue plant",
        description="Control a plant of the catalogue (pwaopt.models, e.g. nl2) with the switched "
        "one-step-ahead controller of a saved PWARX model (thesis chapter 4) and print the tracking "
        "table; writes a CSV of the run and a figure.",
    )
    ctl.add_argument("model", type=Path, metavar="MODEL.json")
    ctl.add_argument("--plant", required=True, help="catalogue plant name (pwaopt.models.names())")
    ctl.add_argument("--reference", required=True, metavar="SPEC", help=_REFERENCE_HELP)
    ctl.add_argument("--method", default="IV",
                     help="how the mode is chosen: I, II, III, IV or V, or a list such as IV,V (default: IV)")
    ctl.add_argument("--solver", default="exact", choices=("exact", "ipopt", "qp"),
                     help="Method IV's solver (default: exact)")
    ctl.add_argument("--lam", type=float, default=0.0, help="input weight lambda of (4.10) (default: 0)")
    ctl.add_argument("--u-bounds", type=float, nargs=2, default=None, metavar=("LO", "HI"), help="input bounds")
    ctl.add_argument("--steps", type=int, default=200, help="samples of a named reference (default: 200)")
    ctl.add_argument("--noise", type=float, default=0.0, help="measurement noise std (default: 0)")
    ctl.add_argument("--seed", type=int, default=0, help="seed of the noise and random switching (default: 0)")
    ctl.add_argument("-o", "--output", type=Path, default=None, metavar="OUT.csv",
                     help="CSV of the run (default: MODEL-control.csv beside MODEL)")
    ctl.add_argument("--figure", type=Path, default=None, metavar="PATH",
                     help="figure to write (default: OUT.png beside OUT.csv)")

    # transition ------------------------------------------------------------
    tr = sub.add_parser(
        "transition", parents=[common], help="the N^p input-output transition models of a switched system",
        description="Derive the N^p input-output transition models (5.39) of a switched linear "
        "state-space system x(t+1) = A_s x(t) + B_s u(t), y(t) = C x(t) (thesis section 5.4.1) given as "
        'JSON {"A": [A_1, ..., A_N], "B": [B_1, ..., B_N], "C": C} (C may also be a list of N matrices); '
        "prints them as equations and saves them as JSON.  Modes are numbered from 0.",
    )
    tr.add_argument("spec", type=Path, metavar="SPEC.json")
    tr.add_argument("--symbolic", action="store_true",
                    help="entries may be names (strings such as \"a1\"): coefficients become expressions in them")
    tr.add_argument("-o", "--output", type=Path, default=None, metavar="OUT.json",
                    help="file to write (default: SPEC-transition.json beside SPEC)")

    # study -----------------------------------------------------------------
    st = sub.add_parser(
        "study", parents=[common], help="run studies (thesis tables and figures, benchmarks) and report",
        description="Run one study, several, or 'all'.  Each writes DIR/NAME.json, DIR/NAME.md and its "
        "figures; several (or 'all') also write the report DIR/index.md and the self-contained "
        "DIR/index.html with every table beside the thesis's and every figure.",
    )
    st.add_argument("name", nargs="*", help="study name(s) (see --list), or 'all'")
    st.add_argument("--list", action="store_true", help="list the studies and exit")
    st.add_argument("--out", type=Path, default=Path("out"), help="output folder (default: out)")
    st.add_argument("--quick", action="store_true", help="small, seconds-long versions")
    st.add_argument("--seed", type=int, default=0, help="base random seed (default: 0)")
    st.add_argument("--jobs", type=int, default=1,
                    help="local processes (or local Dask workers) for independent cases; with several "
                    "studies, the studies run side by side (default: 1)")
    st.add_argument("--backend", default="loky", choices=("loky", "dask"),
                    help="where cases run: local joblib processes, or a Dask cluster (pip install "
                    "'pwaopt[dask]') (default: loky)")
    st.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="Dask scheduler address, e.g. tcp://10.0.0.1:8786 (default: a local cluster of --jobs workers)")
    st.add_argument("--data", type=Path, default=None,
                    help="folder holding cascaded_tanks.csv (default: $PWAOPT_DATA, else ../shared/data if present)")

    rep = sub.add_parser("report", parents=[common], help="(re)write the report of a folder of study results",
                         description="Write DIR/index.md and DIR/index.html from the DIR/NAME.json files.")
    rep.add_argument("folder", type=Path, metavar="DIR")
    return parser


# --------------------------------------------------------------------------- helpers
def _show_warning(message: Any, category: type, filename: str, lineno: int, file: Any = None,
                  line: str | None = None) -> None:
    text = " ".join(str(message).split())
    print(f"pwaopt: warning: {category.__name__}: {text}", file=sys.stderr if file is None else file)


def _int_list(text: str, name: str, minimum: int) -> list[int]:
    items = [s.strip() for s in str(text).split(",") if s.strip()]
    if not items:
        raise ValueError(f"{name} needs at least one value")
    out = []
    for s in items:
        try:
            v = int(s)
        except ValueError:
            raise ValueError(f"{name} must be integers (e.g. 1,2,4), got {s!r}") from None
        if v < minimum:
            raise ValueError(f"{name} must be at least {minimum}, got {v}")
        out.append(v)
    return out


def _read_signals(path: Path, u_spec: str, y_spec: str | None, *,
                  min_rows: int = 2) -> tuple[Any, np.ndarray, np.ndarray | None, list[str]]:
    """Read the input column(s) and the output column of a CSV file."""
    from pwaopt.io import read_csv, split_columns

    table = read_csv(path, min_rows=min_rows)
    u_cols = split_columns(u_spec)
    if not u_cols:
        raise ValueError("--u needs at least one column")
    U = table.columns_array(u_cols)
    y = table.column(y_spec) if y_spec else None
    u = U[:, 0] if U.shape[1] == 1 else U
    return table, u, y, u_cols


def _default_beside(path: Path, suffix: str) -> Path:
    return path.with_name(f"{path.stem}{suffix}")


def _new_figure(rows: int = 2) -> tuple[Any, list[Any]]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 2.4 * rows + 0.6))
    axes = [fig.add_subplot(rows, 1, i + 1) for i in range(rows)]
    return fig, axes


def _save_figure(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    return path


def _plot_outputs(ax: Any, y: np.ndarray, curves: list[tuple[np.ndarray, str, str]], title: str) -> int:
    """Measured ``y`` and model ``curves`` (series, style, label) over the first samples; returns how many."""
    n_show = min(len(y), _FIGURE_SAMPLES)
    t = np.arange(n_show)
    ax.plot(t, y[:n_show], "k", lw=1, label="measured")
    for series, style, label in curves:
        ax.plot(t, series[:n_show], style, lw=1, label=label)
    ax.set_ylabel("y")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title + (f", first {n_show} of {len(y)} samples" if n_show < len(y) else ""))
    return n_show


def _fit_text(value: float) -> str:
    return "n/a (diverged)" if not np.isfinite(value) else f"{value:.2f} %"


def _load_model(path: Path, *, smooth: bool = False) -> Any:
    """The PWARX model of a file; with ``smooth``, also a SmoothPWARX file (of ``pwaopt refine``)."""
    from pwaopt.exceptions import ModelFileError
    from pwaopt.pwarx import PWARX
    from pwaopt.pwarx.model_file import read_json
    from pwaopt.pwarx.smooth import SMOOTH_FILE_FORMAT, SmoothPWARX

    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        doc = read_json(path)
        if isinstance(doc, dict) and doc.get("format") == SMOOTH_FILE_FORMAT:
            if not smooth:
                raise ModelFileError(
                    "this is a SmoothPWARX model (of 'pwaopt refine'), this command needs a PWARX model: "
                    "write the refined model's hard limit with 'pwaopt refine --hard OUT_HARD.json'"
                )
            return SmoothPWARX.from_dict(doc)
        return PWARX.from_dict(doc)
    except ModelFileError as exc:
        raise ModelFileError(f"{path}: {exc}") from None


def _parse_limits(values: Sequence[str] | None, option: str) -> tuple[float | None, float | None] | None:
    """The ``(lo, hi)`` of a two-value option such as ``--output-limits none 10`` (None: no limits)."""
    if values is None:
        return None
    out: list[float | None] = []
    for v in values:
        text = str(v).strip()
        if text.lower() == "none":
            out.append(None)
            continue
        try:
            x = float(text)
        except ValueError:
            raise ValueError(f"{option} takes two numbers LO HI ('none' for no limit on a side), got {v!r}") from None
        if not np.isfinite(x):
            raise ValueError(f"{option}: {v!r} is not a finite number (use 'none' for no limit on that side)")
        out.append(x)
    lo, hi = out
    if lo is None and hi is None:
        return None
    if lo is not None and hi is not None and not lo < hi:
        raise ValueError(f"{option} needs LO < HI, got {values[0]} {values[1]}")
    return lo, hi


def _limits_text(limits: Any) -> str:
    lo, hi = limits
    return f"[{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}]"


def _score(model: Any, u: Any, y: np.ndarray, kind: str) -> float:
    """Fit (3.27) as :meth:`pwaopt.PWARX.score` (which a SmoothPWARX lacks)."""
    if hasattr(model, "score"):
        return model.score(u, y, kind=kind)
    from pwaopt.metrics import fit_percent

    if kind == "one-step":
        return float(fit_percent(y, model.predict(u, y)))
    n0 = model.n_start
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = model.simulate(u, y[:n0])
    return float(fit_percent(y[n0:], sim[n0:])) if np.all(np.isfinite(sim)) else -np.inf


def _free_run_rms(model: Any, u: Any, y: np.ndarray) -> tuple[float, np.ndarray]:
    """RMS free-run error over ``t >= max(na, nb)``, started from the measured first outputs (inf: diverged)."""
    n0 = model.n_start
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = model.simulate(u, y[:n0])
    if not np.all(np.isfinite(sim)):
        return float("inf"), sim
    return float(np.sqrt(np.mean((sim[n0:] - y[n0:]) ** 2))), sim


def _rms_text(value: float) -> str:
    return "diverged" if not np.isfinite(value) else f"{value:.6g}"


# --------------------------------------------------------------------------- identify
def _cmd_identify(args: argparse.Namespace) -> int:
    from pwaopt.pwarx import PWARX

    Ns = _int_list(args.models or ("1,2,4" if args.select else "4"), "-N/--models", 1)
    nas = _int_list(args.na or ("1,2,3" if args.select else "2"), "--na", 0)
    nbs = _int_list(args.nb or ("1,2,3" if args.select else "2"), "--nb", 0)
    if args.jobs < 1:
        raise ValueError(f"--jobs must be at least 1, got {args.jobs}")
    if not args.select and max(len(Ns), len(nas), len(nbs)) > 1:
        raise ValueError("lists of N, na or nb need --select (to choose among them)")
    limits = _parse_limits(args.output_limits, "--output-limits")
    n0 = max(max(nas), max(nbs))
    _, u, y, _ = _read_signals(args.data, args.u, args.y, min_rows=n0 + 3)
    u_val = y_val = None
    if args.validation is not None:
        _, u_val, y_val, _ = _read_signals(args.validation, args.u, args.y, min_rows=n0 + 3)
    start = time.perf_counter()
    if args.select:
        from pwaopt.pwarx.selection import select_order

        sel = select_order(u, y, u_val, y_val, n_models=Ns, na=nas, nb=nbs, kind=args.criterion,
                              method=args.method, classifier=args.classifier, regressor=args.regressor,
                              output_limits=limits, random_state=args.seed, n_jobs=args.jobs)
        from pwaopt.studies.report import _md_table

        cols = ("n_models", "na", "nb", "n_params", "fit_estimation", "fit_one_step", "fit_simulation", "error")
        print(f"order selection ({sel.kind} validation Fit, %):")
        print(_md_table([{c: r.get(c) for c in cols} for r in sel.table]))
        model = sel.model
        if u_val is None:
            n_val = round(0.3 * len(y))
            u_fit, y_fit, u_val, y_val = u[:-n_val], y[:-n_val], u[-n_val:], y[-n_val:]
        else:
            u_fit, y_fit = u, y
    else:
        model = PWARX(n_models=Ns[0], na=nas[0], nb=nbs[0], method=args.method, classifier=args.classifier,
                      regressor=args.regressor, random_state=args.seed, output_limits=limits).fit(u, y)
        u_fit, y_fit = u, y
    seconds = time.perf_counter() - start
    args.output.parent.mkdir(parents=True, exist_ok=True)
    model.save(args.output)
    fit1 = model.score(u_fit, y_fit, kind="one-step")
    fits = model.score(u_fit, y_fit, kind="simulation")
    print(f"identified PWARX: N={model.n_models}, na={model.na}, nb={model.nb}, method={model.method}, "
          f"classifier={model.classifier}, regressor={model.regressor}"
          + ("" if limits is None else f", output limits {_limits_text(limits)}")
          + f" ({seconds:.1f} s, {len(y_fit)} samples)")
    print(f"Fit on the estimation data: one-step {_fit_text(fit1)}, free run {_fit_text(fits)}")
    if u_val is not None:
        v1 = model.score(u_val, y_val, kind="one-step")
        vs = model.score(u_val, y_val, kind="simulation")
        print(f"Fit on the validation data: one-step {_fit_text(v1)}, free run {_fit_text(vs)}")
    print("theta (one row per local model: coefficients of x(t), then the affine term):")
    for m, row in enumerate(model.theta_):
        print(f"  mode {m}: " + " ".join(f"{v: .4f}" for v in row))
    # figure: measured, one-step and free-run on the estimation data
    y_pred = model.predict(u_fit, y_fit)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        y_sim = model.simulate(u_fit, y_fit[: model.n_start])
    modes = np.full(len(y_fit), np.nan)
    from pwaopt.regressors import arx_regressors

    reg = arx_regressors(u_fit, y_fit, model.na, model.nb)
    modes[reg.t + 1] = model.mode(model.classifier_input(reg.X))
    fig, (ax, axm) = _new_figure(2)
    n_show = _plot_outputs(ax, y_fit, [(y_pred, "C0", f"one step ({_fit_text(fit1)})"),
                                       (y_sim, "C1--", f"free run ({_fit_text(fits)})")],
                           f"PWARX N={model.n_models}, na={model.na}, nb={model.nb}: {args.data.name}")
    t = np.arange(n_show)
    modes = modes[:n_show]
    axm.step(t, modes, "C2", where="post", lw=0.8)
    axm.set_ylabel("mode (one step)")
    axm.set_xlabel("sample")
    fig_path = _save_figure(fig, args.figure or args.output.with_suffix(".png"))
    print(f"wrote {args.output}, {fig_path}")
    return 0


# --------------------------------------------------------------------------- refine
def _cmd_refine(args: argparse.Namespace) -> int:
    from pwaopt.pwarx.refine import refine
    from pwaopt.pwarx.smooth import SmoothPWARX

    if args.temperature is not None and not (np.isfinite(args.temperature) and args.temperature > 0):
        raise ValueError(f"--temperature must be a positive number, got {args.temperature:g}")
    if not (np.isfinite(args.reg) and args.reg >= 0):
        raise ValueError(f"--reg must be a number >= 0, got {args.reg:g}")
    if args.max_iter < 1:
        raise ValueError(f"--max-iter must be at least 1, got {args.max_iter}")
    if args.segments is not None and args.segments < 1:
        raise ValueError(f"--segments must be at least 1, got {args.segments}")
    if args.patience is not None:
        if args.patience < 1:
            raise ValueError(f"--patience must be at least 1, got {args.patience}")
        if args.validation is None:
            raise ValueError("--patience needs --validation (early stopping is on held-out data)")
    bounds = _parse_limits(args.output_bounds, "--output-bounds")
    out = args.output or _default_beside(args.model, "-refined.json")
    outputs = {"-o/--output": out, **({"--hard": args.hard} if args.hard is not None else {})}
    for name, path in outputs.items():
        if path.resolve() == args.model.resolve():
            raise ValueError(f"{name} names the input model {args.model}: write the refined model elsewhere")
    if args.hard is not None and args.hard.resolve() == out.resolve():
        raise ValueError(f"--hard and -o/--output name the same file {out}: give two files")
    model = _load_model(args.model, smooth=True)
    n0 = model.n_start
    records = []
    for path in (args.data, args.validation):
        if path is not None:
            _, uu, yy, u_cols = _read_signals(path, args.u, args.y, min_rows=n0 + 2)
            if len(u_cols) != model.n_u_:
                raise ValueError(f"{path}: --u gives {len(u_cols)} input column(s) but {args.model.name} "
                                 f"has {model.n_u_} input(s)")
            records.append((uu, yy))
    (u, y), val = records[0], (records[1] if len(records) > 1 else None)
    if args.segments is not None and args.segments > len(y) - n0:
        raise ValueError(f"--segments must be at most the {len(y) - n0} simulated samples of {args.data.name}, "
                         f"got {args.segments}")
    res = refine(model, u, y, temperature=args.temperature, segments=args.segments, reg=args.reg,
                 output_bounds=bounds, max_iter=args.max_iter, hessian=args.hessian, validation=val,
                 patience=args.patience)
    refined, start = res.model, res.start
    hard_before, hard_after = start.to_pwarx(), res.pwarx
    kind = "SmoothPWARX" if isinstance(model, SmoothPWARX) else "PWARX"
    print(f"refined {kind} {args.model.name} (N={refined.n_models}, na={refined.na}, nb={refined.nb}) on "
          f"{args.data.name} ({len(y)} samples): temperature {res.temperature:g}, {res.segments} segment(s), "
          f"reg {args.reg:g}, {args.hessian} Hessian" + ("" if bounds is None else
                                                          f", output bounds {_limits_text(bounds)}"))
    print(f"IPOPT: {res.status}, {res.iterations} iterations, {res.seconds:.1f} s"
          + (f", stopped early (--patience {args.patience})" if res.stopped_early else ""))
    print(f"cost J: {res.initial_cost:.6g} -> {res.final_cost:.6g}"
          + ("" if res.accepted else " (no improvement: the starting model is kept)"))
    rms0, sim0 = _free_run_rms(start, u, y)
    rms1, sim1 = _free_run_rms(refined, u, y)
    h0, _ = _free_run_rms(hard_before, u, y)
    h1, _ = _free_run_rms(hard_after, u, y)
    print(f"free-run RMS on {args.data.name}: {_rms_text(rms0)} -> {_rms_text(rms1)} "
          f"(hard limit: {_rms_text(h0)} -> {_rms_text(h1)})")
    if val is not None:
        v0, vsim0 = _free_run_rms(start, *val)
        v1, vsim1 = _free_run_rms(refined, *val)
        vh0, _ = _free_run_rms(hard_before, *val)
        vh1, _ = _free_run_rms(hard_after, *val)
        chosen = "the start" if res.best_iteration < 0 else f"iterate {res.best_iteration}"
        print(f"free-run RMS on {args.validation.name}: {_rms_text(v0)} -> {_rms_text(v1)} "
              f"(hard limit: {_rms_text(vh0)} -> {_rms_text(vh1)}); kept {chosen}, the best on it")
    out.parent.mkdir(parents=True, exist_ok=True)
    refined.save(out)
    written = [out]
    if args.hard is not None:
        args.hard.parent.mkdir(parents=True, exist_ok=True)
        hard_after.save(args.hard)
        written.append(args.hard)
    panels = [(args.data.name, y, sim0, sim1, rms0, rms1)]
    if val is not None:
        panels.append((args.validation.name, val[1], vsim0, vsim1, v0, v1))
    fig, axes = _new_figure(len(panels))
    for k, (ax, (name, yy, s0, s1, r0, r1)) in enumerate(zip(axes, panels)):
        _plot_outputs(ax, yy, [(s0, "C1--", f"free run before (RMS {_rms_text(r0)})"),
                               (s1, "C0", f"free run after (RMS {_rms_text(r1)})")],
                      ("refinement of " + args.model.name + ": " if k == 0 else "validation: ") + name)
    axes[-1].set_xlabel("sample")
    fig.tight_layout()
    fig_path = _save_figure(fig, args.figure or out.with_suffix(".png"))
    written.append(fig_path)
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


# --------------------------------------------------------------------------- simulate / predict
def _cmd_simulate_predict(args: argparse.Namespace) -> int:
    from pwaopt.io import split_columns, write_csv

    model = _load_model(args.model, smooth=True)
    simulate = args.command == "simulate"
    n0 = model.n_start
    y_col = args.y
    if simulate and y_col is None:
        from pwaopt.io import read_csv

        y_col = "y" if "y" in read_csv(args.data).columns else None
    table, u, y, _ = _read_signals(args.data, args.u, y_col, min_rows=n0 + 1)
    if simulate:
        if args.y_init is not None:
            try:
                y0 = np.array([float(s) for s in args.y_init.split(",")])
            except ValueError:
                raise ValueError(f"--y-init must be numbers separated by commas, got {args.y_init!r}") from None
        elif y is not None:
            y0 = y[:n0]
        else:
            y0 = np.zeros(n0)
            print(f"note: no output column: the first {n0} outputs are taken as 0 (see --y-init)", file=sys.stderr)
        y_model = model.simulate(u, y0)
        label, kind = "y_simulated", "simulation"
    else:
        if y is None:  # pragma: no cover  (predict requires y; _read_signals raised)
            raise ValueError("predict needs the measured output column (--y)")
        y_model = model.predict(u, y)
        label, kind = "y_predicted", "one-step"
    out = args.output or _default_beside(args.data, f"-{args.command}.csv")
    cols: dict[str, Any] = {"t": np.arange(len(y_model))}
    U = np.asarray(u).reshape(len(y_model), -1)
    for j, c in enumerate(split_columns(args.u)):
        cols[table.columns[table.index(c)] or f"u{j}"] = U[:, j]
    if y is not None:
        cols["y"] = y
    cols[label] = y_model
    write_csv(out, cols)
    fig, (ax, axu) = _new_figure(2)
    t = np.arange(len(y_model))
    title = f"{args.command} of {args.model.name} on {args.data.name}"
    if y is not None:
        fit = _score(model, u, y, kind)
        print(f"Fit ({kind}, 3.27): {_fit_text(fit)} over {len(y)} samples")
        ax.plot(t, y, "k", lw=1, label="measured")
        title += f": Fit {_fit_text(fit)}"
    ax.plot(t, y_model, "C1--" if simulate else "C0", lw=1, label=label.replace("_", " "))
    ax.set_ylabel("y")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title)
    axu.plot(t, U, lw=0.8)
    axu.set_ylabel("u")
    axu.set_xlabel("sample")
    fig_path = _save_figure(fig, args.figure or out.with_suffix(".png"))
    print(f"wrote {out}, {fig_path}")
    return 0


# --------------------------------------------------------------------------- control
def parse_reference(spec: str, steps: int) -> np.ndarray:
    """The reference of a ``--reference`` SPEC (see ``pwaopt control --help``).

    Parameters
    ----------
    spec : str
        ``"4.21"`` (a named reference of :mod:`pwaopt.signals`),
        ``"square:AMP:PERIOD"``, ``"sine:AMP:PERIOD"``, ``"const:VALUE"`` or
        ``"FILE.csv:COLUMN"``.
    steps : int
        Length of a generated reference.

    Raises
    ------
    ValueError
        On an unknown or malformed SPEC (DataError for a bad CSV file).
    """
    from pwaopt import signals
    from pwaopt.io import read_csv

    if steps < 2:
        raise ValueError(f"--steps must be at least 2, got {steps}")
    spec = spec.strip()
    if spec in NAMED_REFERENCES:
        return getattr(signals, "reference_" + spec.replace(".", "_"))(steps)
    kind, _, rest = spec.partition(":")
    if kind.lower().endswith(".csv"):
        if not rest:
            raise ValueError(f"reference {spec!r}: give the column as FILE.csv:COLUMN")
        return read_csv(kind, min_rows=2).column(rest)
    parts = rest.split(":") if rest else []
    try:
        nums = [float(p) for p in parts]
    except ValueError:
        nums = None
    if kind in ("square", "sine") and nums is not None and len(nums) == 2 and nums[1] >= 2:
        amp, period = nums
        if kind == "square":
            if period != int(period):
                raise ValueError(f"reference {spec!r}: the square wave's PERIOD must be an integer")
            return signals.square_wave(steps, period=int(period), low=-amp, high=amp)
        return amp * np.sin(2 * np.pi * np.arange(steps) / period)
    if kind == "const" and nums is not None and len(nums) == 1:
        return np.full(steps, nums[0])
    raise ValueError(
        f"unknown reference {spec!r}: use one of {', '.join(NAMED_REFERENCES)}, square:AMP:PERIOD, "
        "sine:AMP:PERIOD, const:VALUE or FILE.csv:COLUMN"
    )


def _cmd_control(args: argparse.Namespace) -> int:
    from pwaopt import models
    from pwaopt.control.closed_loop import closed_loop
    from pwaopt.control import OneStepAhead
    from pwaopt.io import write_csv
    from pwaopt.studies.report import _md_table

    model = _load_model(args.model)
    plant = models.get(args.plant)
    reference = parse_reference(args.reference, args.steps)
    methods = [m.strip() for m in args.method.split(",") if m.strip()]
    if not methods:
        raise ValueError("--method needs at least one of I, II, III, IV, V")
    rows, runs = [], {}
    for method in methods:
        ctrl = OneStepAhead(model, method=method, solver=args.solver, lam=args.lam,
                            u_bounds=None if args.u_bounds is None else tuple(args.u_bounds))
        res = closed_loop(plant, ctrl, reference, noise=args.noise, random_state=args.seed)
        runs[method] = res
        e = res.error[1:]
        rows.append({
            "method": method + (f" ({args.solver})" if method == "IV" else ""),
            "steps": len(reference),
            "error variance": res.tracking_error_variance(),
            "RMS error": float(np.sqrt(np.mean(e**2))),
            "max abs error": float(np.max(np.abs(e))),
            "max abs u": float(np.max(np.abs(res.u))),
            "mode switches": int(np.count_nonzero(np.diff(res.mode))),
            "fallback steps": res.n_infeasible,
            "ms per step": 1e3 * res.mean_step_seconds,
        })
    print(f"closed loop: plant {args.plant}, model {args.model.name} (N={model.n_models}), "
          f"reference {args.reference}, lambda={args.lam:g}, noise std {args.noise:g}")
    print(_md_table(rows))
    out = args.output or _default_beside(args.model, "-control.csv")
    cols: dict[str, Any] = {"t": np.arange(len(reference)), "reference": reference}
    for method, res in runs.items():
        sfx = "" if len(runs) == 1 else f"_{method}"
        cols[f"y{sfx}"] = res.y
        U = np.asarray(res.u).reshape(len(reference), -1)
        for j in range(U.shape[1]):
            cols[f"u{sfx}" if U.shape[1] == 1 else f"u{j}{sfx}"] = U[:, j]
        cols[f"mode{sfx}"] = res.mode
    write_csv(out, cols)
    fig, (ax, axu, axm) = _new_figure(3)
    t = np.arange(len(reference))
    ax.plot(t, reference, "k", lw=1.2, label="reference")
    for k, (method, res) in enumerate(runs.items()):
        ax.plot(t, res.y, f"C{k}", lw=1, label=f"y, Method {method}")
        axu.plot(t, res.u, f"C{k}", lw=0.8)
        axm.step(t, res.mode, f"C{k}", where="post", lw=0.8)
    ax.set_ylabel("y")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"One-step-ahead control of {args.plant} with {args.model.name}")
    axu.set_ylabel("u")
    axm.set_ylabel("mode")
    axm.set_xlabel("sample")
    fig_path = _save_figure(fig, args.figure or out.with_suffix(".png"))
    print(f"wrote {out}, {fig_path}")
    return 0


# --------------------------------------------------------------------------- transition
def _matrix_from_json(value: Any, where: str, symbols: dict[str, Any], symbolic: bool, role: str) -> Any:
    """A numpy array, or a casadi.SX when it holds names (with ``symbolic``)."""
    from pwaopt.exceptions import DataError

    def names_in(v: Any) -> bool:
        return isinstance(v, str) or (isinstance(v, list) and any(names_in(x) for x in v))

    def check(v: Any) -> None:
        if isinstance(v, list):
            for x in v:
                check(x)
        elif isinstance(v, bool) or not isinstance(v, (int, float, str)):
            raise DataError(f"{where} must hold numbers{' or names' if symbolic else ''}, found {v!r}")

    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [[value]]
    if not isinstance(value, list) or not value:
        raise DataError(f"{where} must be a non-empty matrix (a list of rows), got {value!r}")
    check(value)
    rows = value if isinstance(value[0], list) else ([value] if role == "C" else [[v] for v in value])
    if any(not isinstance(r, list) for r in rows) or len({len(r) for r in rows}) != 1:
        raise DataError(f"{where} is not a rectangular matrix (rows of equal length)")
    if not names_in(rows):
        return np.array(rows, dtype=float)
    if not symbolic:
        raise DataError(f"{where} holds names ({next(_first_name(rows))!r}): add --symbolic for symbolic coefficients")
    import casadi as ca

    out = ca.SX(len(rows), len(rows[0]))
    for i, r in enumerate(rows):
        for j, v in enumerate(r):
            if isinstance(v, str):
                name = v.strip()
                if not name.isidentifier():
                    raise DataError(f"{where}: {v!r} is not a valid symbol name")
                symbols.setdefault(name, ca.SX.sym(name))
                out[i, j] = symbols[name]
            else:
                out[i, j] = float(v)
    return out


def _first_name(v: Any) -> Any:
    if isinstance(v, str):
        yield v
    elif isinstance(v, list):
        for x in v:
            yield from _first_name(x)


def _fmt_coef(c: Any, symbolic: bool) -> str:
    if symbolic:
        import casadi as ca

        c = ca.simplify(ca.SX(c))
        if c.shape == (1, 1):
            return str(c[0, 0])
        return "[" + "; ".join(", ".join(str(c[i, j]) for j in range(c.shape[1])) for i in range(c.shape[0])) + "]"
    a = np.asarray(c, dtype=float)
    if a.size == 1:
        return f"{float(a.ravel()[0]):.6g}"
    return "[" + "; ".join(", ".join(f"{v:.6g}" for v in row) for row in a) + "]"


def _coef_json(c: Any, symbolic: bool) -> Any:
    if symbolic:
        import casadi as ca

        c = ca.simplify(ca.SX(c))
        return [[str(c[i, j]) for j in range(c.shape[1])] for i in range(c.shape[0])]
    return np.asarray(c, dtype=float).tolist()


def _cmd_transition(args: argparse.Namespace) -> int:
    import json

    from pwaopt.exceptions import DataError
    from pwaopt.io import read_json
    from pwaopt.transition import transition_models

    spec = read_json(args.spec, what="switched system description", keys=("A", "B", "C"))
    symbols: dict[str, Any] = {}
    for key in ("A", "B"):
        if not isinstance(spec[key], list) or not spec[key]:
            raise DataError(f"{args.spec}: {key!r} must be a list of one matrix per mode")
    if len(spec["A"]) != len(spec["B"]):
        raise DataError(f"{args.spec}: 'A' has {len(spec['A'])} matrices but 'B' has {len(spec['B'])} (one per mode)")
    As = [_matrix_from_json(a, f"{args.spec}: A[{i}]", symbols, args.symbolic, "A") for i, a in enumerate(spec["A"])]
    Bs = [_matrix_from_json(b, f"{args.spec}: B[{i}]", symbols, args.symbolic, "B") for i, b in enumerate(spec["B"])]
    C_raw = spec["C"]
    per_mode = (isinstance(C_raw, list) and C_raw and isinstance(C_raw[0], list) and C_raw[0]
                and isinstance(C_raw[0][0], list))
    if per_mode:
        C: Any = [_matrix_from_json(c, f"{args.spec}: C[{i}]", symbols, args.symbolic, "C") for i, c in enumerate(C_raw)]
    else:
        C = _matrix_from_json(C_raw, f"{args.spec}: C", symbols, args.symbolic, "C")
    symbolic = bool(symbols)
    try:
        tms = transition_models(As, Bs, C, symbolic=symbolic)
    except ValueError as exc:  # DataError, UnobservableError
        raise type(exc)(f"{args.spec}: {exc}") from None
    first = next(iter(tms.values()))
    p, r, q = first.order, first.n_outputs, first.n_inputs
    print(f"{len(As)} modes, state dimension p={p}, {q} input(s), {r} output(s): {len(tms)} transition models "
          f"(5.39), y(t+{p}) from y(t..t+{p - 1}) and u(t..t+{p - 1}); modes numbered from 0"
          + (f"; symbols {', '.join(sorted(symbols))}" if symbolic else ""))
    for seq, tm in tms.items():
        terms = [f"({_fmt_coef(tm.alpha[i], symbolic)}) y(t+{i})" for i in reversed(range(p))]
        terms += [f"({_fmt_coef(tm.beta[i], symbolic)}) u(t+{i})" for i in reversed(range(p))]
        print(f"  sigma={seq}: y(t+{p}) = " + " + ".join(terms).replace("y(t+0)", "y(t)").replace("u(t+0)", "u(t)"))
    out = args.output or _default_beside(args.spec, "-transition.json")
    doc = {
        "format": "pwaopt.transition_models",
        "format_version": 1,
        "n_modes": len(As),
        "order": p,
        "n_inputs": q,
        "n_outputs": r,
        "symbolic": symbolic,
        "symbols": sorted(symbols),
        "equation": "y(t+p) = sum_i alpha[i] y(t+i) + sum_i beta[i] u(t+i), i = 0..p-1 (5.39)",
        "models": [
            {"sequence": list(seq), "alpha": [_coef_json(a, symbolic) for a in tm.alpha],
             "beta": [_coef_json(b, symbolic) for b in tm.beta]}
            for seq, tm in tms.items()
        ],
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {out}")
    return 0


# --------------------------------------------------------------------------- study / report
def _cmd_study(args: argparse.Namespace) -> int:
    from pwaopt import studies
    from pwaopt.studies import _framework as fw

    if args.list:
        for name in studies.names():
            print(f"{name:28s} {studies.get(name).title}")
        return 0
    if not args.name:
        raise ValueError("give a study name, or --list to see them")
    if args.jobs < 1:
        raise ValueError(f"--jobs must be at least 1, got {args.jobs}")
    if args.scheduler and args.backend != "dask":
        raise ValueError("--scheduler needs --backend dask")
    names = list(args.name)
    if names == ["all"]:
        names = studies.names()
    elif "all" in names:
        raise ValueError("'all' runs every study: give it alone")
    try:
        if len(names) == 1 and args.name != ["all"]:
            doc = fw.run_study(names[0], args.out, quick=args.quick, seed=args.seed, jobs=args.jobs,
                               data_dir=args.data, backend=args.backend, scheduler=args.scheduler)
            print(f"{doc['study']}: {doc['title']}  ({doc['seconds']:.1f} s)")
            print(fw.markdown_table(doc["table"]))
            if doc["reference"]:
                print("thesis:")
                print(fw.markdown_table(doc["reference"]))
            for note in doc["notes"]:
                print(f"note: {note}")
            print(f"wrote {args.out / (names[0] + '.json')}, {args.out / (names[0] + '.md')}"
                  + "".join(f", {args.out / f}" for f in doc["figures"]))
            return 0
        start = time.perf_counter()
        docs = fw.run_studies(names, args.out, quick=args.quick, seed=args.seed, jobs=args.jobs,
                              data_dir=args.data, backend=args.backend, scheduler=args.scheduler)
        wall = time.perf_counter() - start
    finally:
        if args.backend == "dask":
            fw.close_dask()
    from pwaopt.studies.report import summary_row, write_report

    md, html = write_report(args.out, docs, wall_seconds=wall)
    failed = [d for d in docs if d.get("error")]
    for d in docs:
        row = summary_row(d)
        med = row["median rel. diff"]
        print(f"{d['study']:28s} {d['seconds']:7.1f} s  {len(d['table']):3d} rows"
              + (f"  vs thesis: {row['values compared']} values, median rel. diff {med:.3f}" if med is not None else "")
              + (f"  FAILED: {d['error']}" if d.get("error") else ""))
    print(f"{len(docs)} studies in {wall:.1f} s wall time (jobs={args.jobs}, backend={args.backend}); "
          f"wrote {md}, {html}")
    if failed:
        print(f"pwaopt study: error: {len(failed)} of {len(docs)} studies failed: "
              + ", ".join(d["study"] for d in failed), file=sys.stderr)
        return 1
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from pwaopt.studies.report import load_documents, write_report

    docs = load_documents(args.folder)
    if not docs:
        raise ValueError(f"{args.folder} holds no study results (NAME.json written by 'pwaopt study')")
    md, html = write_report(args.folder, docs)
    print(f"{len(docs)} studies; wrote {md}, {html}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from pwaopt.studies._demo import run_demo

    print(run_demo(args.out, seed=args.seed))
    return 0


# --------------------------------------------------------------------------- main
_COMMANDS = {
    "demo": _cmd_demo,
    "identify": _cmd_identify,
    "refine": _cmd_refine,
    "simulate": _cmd_simulate_predict,
    "predict": _cmd_simulate_predict,
    "control": _cmd_control,
    "transition": _cmd_transition,
    "study": _cmd_study,
    "report": _cmd_report,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (0 ok, 1 some studies failed, 2 user error)."""
    from pwaopt import progress
    from pwaopt.exceptions import SolverError

    parser = _build_parser()
    args = parser.parse_args(argv)
    quiet = getattr(args, "quiet", False)
    verbose = getattr(args, "verbose", False)
    level = logging.WARNING if quiet or not verbose else logging.INFO
    logging.basicConfig(level=level, format="%(name)s: %(message)s", force=True)
    previous_switch = progress._SWITCH
    if quiet:
        progress.set_enabled(False)
    if args.command not in _COMMANDS:
        parser.print_help()
        return 2
    previous_show = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        return _COMMANDS[args.command](args)
    except (ValueError, TypeError, OSError, ImportError, SolverError) as exc:
        text = " ".join(str(exc).split()) or type(exc).__name__
        print(f"pwaopt {args.command}: error: {text}", file=sys.stderr)
        return 2
    finally:
        warnings.showwarning = previous_show
        progress.set_enabled(previous_switch)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
