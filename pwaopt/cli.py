"""The ``pwaopt`` command line: identify, refine, simulate, predict, control, transition, study, report, demo.

This is the application on top of the library: the one place that imports
the plant catalogue and the studies, prints, and sets process-wide things
(logging, the progress switch, how warnings are shown).  Errors the user
can fix (a missing file or column, a cell that is not a number, too few
rows, malformed JSON, an unknown study or plant, a bad option, an output
that would overwrite an input, a size over its limit) are reported as ONE
line on stderr, ``pwaopt COMMAND: error: ...``, with exit code 2, never as
a traceback; warnings (a diverging free run or closed loop, a fit that did
not converge) as one line each, ``pwaopt: warning: ...``.

Every command checks all its output paths before it starts (none may be an
input or another output; folders must accept a new file; figure suffixes
must be formats matplotlib writes) and writes them all or nothing through
:class:`pwaopt.output.OutputSet`.  See ``docs/cli.md`` for a tour.
"""

from __future__ import annotations

import argparse
import logging
import os
import re
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["main", "parse_reference"]

logger = logging.getLogger("pwaopt.cli")

#: Samples drawn in the identification figure (the Fit covers all of them).
_FIGURE_SAMPLES = 300

#: Named references of :mod:`pwaopt.signals` accepted by ``--reference``.
NAMED_REFERENCES = ("3.49", "3.51", "4.15", "4.21", "4.27", "4.28", "4.29")

#: Shares of DATA that ``identify --select`` uses without a validation record:
#: the first 60 % to fit the candidates, the next 20 % to choose among them,
#: the last 20 % to test the chosen orders (a third split no choice has seen).
SELECT_SPLIT = (0.6, 0.2, 0.2)

_REFERENCE_HELP = (
    "desired output: a thesis reference of pwaopt.signals by equation number ("
    + ", ".join(NAMED_REFERENCES)
    + "), 'square:AMP:PERIOD' (levels +-AMP, PERIOD samples), 'sine:AMP:PERIOD', "
    "'const:VALUE', or 'FILE.csv:COLUMN' (a column of a CSV file; its length sets --steps)"
)

_INT = re.compile(r"[+-]?[0-9]+", re.ASCII)


# --------------------------------------------------------------------------- option types
def _int_text(text: str, what: str, minimum: int | None = None, maximum: int | None = None) -> int:
    """A strictly decimal integer (no '1_000', no '0x10'), with bounds; ValueError naming ``what``."""
    s = str(text).strip()
    if not _INT.fullmatch(s):
        raise ValueError(f"{what} must be an integer, got {text!r}")
    v = int(s)
    if minimum is not None and v < minimum:
        raise ValueError(f"{what} must be at least {minimum}, got {v}")
    if maximum is not None and v > maximum:
        raise ValueError(f"{what} must be at most {maximum}, got {v}")
    return v


def _number_text(text: str, what: str, *, minimum: float | None = None, strict: bool = False) -> float:
    """A finite decimal number parsed as data cells are (:func:`pwaopt.io.parse_number`), with a lower bound."""
    from pwaopt.io import parse_number

    v = parse_number(text, what)
    if minimum is not None and (v <= minimum if strict else v < minimum):
        raise ValueError(f"{what} must be {'>' if strict else '>='} {minimum:g}, got {text}")
    return v


def _int_type(minimum: int | None = None, maximum: int | None = None) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            return _int_text(text, "the value", minimum, maximum)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc).replace("the value ", "")) from None

    parse.__name__ = "integer"
    return parse


def _float_type(minimum: float | None = None, strict: bool = False) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            return _number_text(text, "the value", minimum=minimum, strict=strict)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc).replace("the value: ", "").replace("the value ", "")) from None

    parse.__name__ = "number"
    return parse


_SEED = _int_type(0, 2**32 - 1)
_POSITIVE_INT = _int_type(1)


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line, like every other error of the CLI."""

    def error(self, message: str) -> Any:  # type: ignore[override]
        text = " ".join(message.split())
        self.exit(2, f"{self.prog}: error: {text} (see '{self.prog} --help')\n")


# --------------------------------------------------------------------------- parser
def _common() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("output control")
    g.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                   help="log progress messages to stderr")
    g.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                   help="no progress bars and no log messages (warnings and errors still show)")
    return p


def _add_signal_columns(p: argparse.ArgumentParser, *, validation: bool) -> None:
    p.add_argument("--u", default="u", metavar="COL",
                   help="input column(s), by header name or 0-based position; several as 'u1,u2' (default: u)")
    p.add_argument("--y", default="y", metavar="COL", help="output column (default: y)")
    if validation:
        p.add_argument("--validation-u", default=None, metavar="COL",
                       help="input column(s) of the validation record (default: --u); with --validation-y and "
                       "no --validation, the validation record is in DATA itself (e.g. uVal beside uEst)")
        p.add_argument("--validation-y", default=None, metavar="COL",
                       help="output column of the validation record (default: --y)")


def _add_figure_options(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument("--figure", type=Path, default=None, metavar="PATH",
                   help=f"figure to write, any format matplotlib writes by its suffix (.png, .pdf, .svg, ...) "
                   f"(default: {default})")
    p.add_argument("--no-figure", action="store_true", help="write no figure")
    p.add_argument("--dt", type=_float_type(0.0, strict=True), default=None, metavar="SECONDS",
                   help="sampling time: the figures' time axes in seconds (default: in samples)")


def _build_parser() -> argparse.ArgumentParser:
    from pwaopt import __version__
    from pwaopt.limits import BYTES_PER_STEP, MAX_MEMORY, MAX_SEQUENCES, MAX_STEPS

    common = _common()
    parser = _Parser(
        prog="pwaopt",
        parents=[common],
        description="Identification and control of switched and nonlinear systems with PWARX models "
        "(Lai Chow Yin, NUS 2011). Data files are CSV with a header row; models are JSON.",
        epilog="Run 'pwaopt COMMAND --help' for the options of a command; docs/cli.md has a worked session.",
    )
    parser.add_argument("--version", action="version", version=f"pwaopt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    # demo ------------------------------------------------------------------
    demo = sub.add_parser(
        "demo", parents=[common], help="run the main job end to end and save a figure",
        description="The main job on nonlinear system 2 (3.28): identify it as two PWARX models (N=4, "
        "LHM + MLP classifier; Classifier I on x(t) and Classifier II on x~(t)) from a uniform random "
        "input, track the reference (4.21) with the one-step-ahead controller under Methods I, IV "
        "(exact) and V, print the tracking table and save the figure OUT/demo.png.")
    demo.add_argument("--out", type=Path, default=Path("pwaopt-demo"), help="output folder (default: pwaopt-demo)")
    demo.add_argument("--seed", type=_SEED, default=0, help="random seed (default: 0)")

    # identify --------------------------------------------------------------
    ide = sub.add_parser(
        "identify", parents=[common], help="fit a PWARX model to input-output data in a CSV file",
        description="Identify a PWARX model in two steps (thesis chapter 3): the N local ARX models by "
        "LGM/LHM, then a classifier of the regressor space.  Prints the one-step and free-run Fit (3.27) "
        "and RMS error on the data (and on the validation record), saves the model as JSON and a figure.",
    )
    ide.add_argument("data", type=Path, metavar="DATA.csv", help="estimation data")
    _add_signal_columns(ide, validation=True)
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
                     help="choose N, na, nb over the lists given (pwaopt.pwarx.selection.select_order) on DATA "
                     "alone: candidates fitted on its first part, chosen on the next; the chosen orders are "
                     "tested on data the choice has not seen (the validation record, else the last 20%% of "
                     "DATA) and the saved model is refitted on all of DATA")
    ide.add_argument("--criterion", default="one-step", choices=("one-step", "simulation"),
                     help="--select criterion: one-step or free-run Fit on the choosing part (default: one-step)")
    ide.add_argument("--validation", type=Path, default=None, metavar="VAL.csv",
                     help="validation record (columns --validation-u/--validation-y, by default --u/--y)")
    ide.add_argument("--output-limits", nargs=2, default=None, metavar=("LO", "HI"),
                     help="known output saturation (e.g. a tank overflowing at 10): predictions and free "
                     "runs are clipped to [LO, HI] and targets at a limit are left out of the fit; "
                     "'none' for no limit on that side, e.g. --output-limits none 10 (default: no limits)")
    ide.add_argument("--seed", type=_SEED, default=0, help="random seed (default: 0)")
    ide.add_argument("--jobs", type=_POSITIVE_INT, default=1, help="processes for --select (default: 1)")
    ide.add_argument("--max-memory", type=_float_type(0.0, strict=True), default=None, metavar="GB",
                     help=f"limit of the LGM/LHM memory estimate, in GB (default: {MAX_MEMORY / 1e9:g})")
    ide.add_argument("-o", "--output", type=Path, default=Path("model.json"), metavar="MODEL.json",
                     help="model file to write (default: model.json)")
    _add_figure_options(ide, "MODEL.png beside MODEL.json")

    # refine ----------------------------------------------------------------
    ref = sub.add_parser(
        "refine", parents=[common], help="refine a saved model by minimising its free-run simulation error",
        description="Refine a saved PWARX (or SmoothPWARX) model on DATA by minimising its free-run "
        "simulation error with IPOPT (pwaopt.pwarx.refine: softmax-gated SmoothPWARX at --temperature, "
        "multiple shooting, regularised toward the start).  With a validation record every iterate is "
        "also run on it and the best one on it is kept (early stopping).  Prints IPOPT's status, "
        "the cost and the free-run RMS error before -> after (runs started from the first max(na, nb) "
        "measured outputs, as 'pwaopt simulate' does), warns when the hard-limit model's free run "
        "diverges; writes the refined SmoothPWARX model as JSON, optionally its hard-limit PWARX "
        "(--hard), and a figure.",
    )
    ref.add_argument("model", type=Path, metavar="MODEL.json", help="starting model (PWARX or SmoothPWARX file)")
    ref.add_argument("data", type=Path, metavar="DATA.csv", help="estimation data (the record refined on)")
    _add_signal_columns(ref, validation=True)
    ref.add_argument("--validation", type=Path, default=None, metavar="VAL.csv",
                     help="held-out record (columns --validation-u/--validation-y, by default --u/--y): the "
                     "iterate with the lowest free-run error on it is returned (never worse than the start on it)")
    ref.add_argument("--temperature", type=_float_type(0.0, strict=True), default=None, metavar="T",
                     help="softmax temperature > 0 of the gate (default: the model's own for a SmoothPWARX "
                     "file, 1 for a PWARX file); smaller keeps the smooth model closer to its hard limit")
    ref.add_argument("--reg", type=_float_type(0.0), default=1e-4, metavar="R",
                     help="weight of ||p - p_start||^2, the pull toward the starting model (default: 1e-4)")
    ref.add_argument("--segments", type=_POSITIVE_INT, default=None, metavar="K",
                     help="multiple-shooting segments, 1 = single shooting (default: about one per 64 samples)")
    ref.add_argument("--max-iter", type=_POSITIVE_INT, default=300, metavar="M",
                     help="IPOPT iteration limit (default: 300)")
    ref.add_argument("--hessian", default="limited-memory", choices=("limited-memory", "exact"),
                     help="IPOPT's L-BFGS approximation or CasADi's exact Hessian (default: limited-memory)")
    ref.add_argument("--output-bounds", nargs=2, default=None, metavar=("LO", "HI"),
                     help="constraints LO <= y_sim(t) <= HI on the simulated outputs; 'none' for no bound "
                     "on that side (default: none)")
    ref.add_argument("--patience", type=_POSITIVE_INT, default=None, metavar="P",
                     help="with a validation record: stop after P iterations without a held-out improvement "
                     "(default: run to --max-iter, still returning the best iterate)")
    ref.add_argument("-o", "--output", type=Path, default=None, metavar="OUT.json",
                     help="refined SmoothPWARX model to write (default: MODEL-refined.json beside MODEL)")
    ref.add_argument("--hard", type=Path, default=None, metavar="OUT_HARD.json",
                     help="also write the refined model's hard limit as a PWARX file (for control, "
                     "pwaopt.PWARX.load)")
    _add_figure_options(ref, "OUT.png beside OUT.json")

    # simulate / predict ----------------------------------------------------
    for name, what in (("simulate", "free-run simulation (the model's own outputs feed back)"),
                       ("predict", "one-step-ahead prediction (measured outputs feed the regressor)")):
        sp = sub.add_parser(
            name, parents=[common], help=f"{what.split(' (')[0]} of a saved model on a CSV file",
            description=f"{what[0].upper() + what[1:]} of a saved PWARX or SmoothPWARX model.  Writes a CSV with the "
            "input(s), the measured output (if any) and the model output, and a figure; prints the "
            "Fit (3.27) and the RMS error when the output column is present."
            + (" Without an output column the first max(na, nb) outputs are taken as 0 (or give --y-init). "
               "A free run that leaves 1e3 times the largest measured |y| is reported as diverged (a warning "
               "naming the first sample)." if name == "simulate" else ""),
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
        _add_figure_options(sp, "OUT.png beside OUT.csv")

    # control ---------------------------------------------------------------
    ctl = sub.add_parser(
        "control", parents=[common], help="closed-loop one-step-ahead or predictive control of a catalogue plant",
        description="Control a plant of the catalogue (pwaopt.models, e.g. nl2) with the switched "
        "one-step-ahead controller of a saved PWARX model (thesis chapter 4), or with --horizon H by "
        "predictive control over the model (exact mixed-integer / enumeration or smooth NLP solvers; "
        "--oracle adds the NMPC on the true plant), and print the tracking "
        "table; writes a CSV of the run and a figure.  A loop whose output leaves 1e3 times "
        "max(|reference|, |y(0)|) is reported as diverged (a warning naming the first sample).",
    )
    ctl.add_argument("model", type=Path, metavar="MODEL.json")
    ctl.add_argument("--plant", required=True, help="catalogue plant name (pwaopt.models.names())")
    ctl.add_argument("--reference", required=True, metavar="SPEC", help=_REFERENCE_HELP)
    ctl.add_argument("--method", default="IV",
                     help="how the mode is chosen: I, II, III, IV or V, or a list such as IV,V (default: IV)")
    ctl.add_argument("--solver", default=None,
                     choices=("exact", "ipopt", "qp", "milp", "miqp", "enumerate", "fatrop", "sqp"),
                     help="Method IV's solver: exact (default), ipopt, qp; with --horizon the predictive "
                     "solver: enumerate (default; exact, quadratic cost), milp (exact, 1-norm cost, HiGHS), "
                     "miqp (exact, Bonmin), ipopt, fatrop or sqp (smooth-model NLP)")
    ctl.add_argument("--horizon", type=_POSITIVE_INT, default=None, metavar="H",
                     help="predictive control over H steps (pwaopt.control.PredictiveControl) instead of the "
                     "one-step methods; the reference is previewed")
    ctl.add_argument("--rate-limit", type=_float_type(0.0, strict=True), default=None, metavar="DU",
                     help="maximum |u(t) - u(t-1)| (both kinds of controller)")
    ctl.add_argument("--y-bounds", type=_float_type(), nargs=2, default=None, metavar=("LO", "HI"),
                     help="output bounds of the predictions (--horizon only)")
    ctl.add_argument("--rho", type=_float_type(0.0), default=0.0,
                     help="weight of the input increments (--horizon only; default: 0)")
    ctl.add_argument("--time-limit", type=_float_type(0.0, strict=True), default=None, metavar="S",
                     help="seconds per solve (--horizon only); a time-out without a solution uses the "
                     "fallback, counted in the table's fallback steps")
    ctl.add_argument("--oracle", action="store_true",
                     help="also run the oracle NMPC on the true plant (same horizon, cost and bounds)")
    ctl.add_argument("--lam", type=_float_type(0.0), default=0.0, help="input weight lambda of (4.10) (default: 0)")
    ctl.add_argument("--u-bounds", type=_float_type(), nargs=2, default=None, metavar=("LO", "HI"),
                     help="input bounds")
    ctl.add_argument("--steps", type=_int_type(2), default=200, help="samples of a named reference (default: 200)")
    ctl.add_argument("--max-steps", type=_POSITIVE_INT, default=MAX_STEPS, metavar="N",
                     help=f"longest run accepted (default: {MAX_STEPS}; a run holds about {BYTES_PER_STEP} bytes per "
                     "step and input)")
    ctl.add_argument("--noise", type=_float_type(0.0), default=0.0, help="measurement noise std (default: 0)")
    ctl.add_argument("--seed", type=_SEED, default=0, help="seed of the noise and random switching (default: 0)")
    ctl.add_argument("-o", "--output", type=Path, default=None, metavar="OUT.csv",
                     help="CSV of the run (default: MODEL-control.csv beside MODEL)")
    _add_figure_options(ctl, "OUT.png beside OUT.csv")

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
    tr.add_argument("--max-sequences", type=_POSITIVE_INT, default=MAX_SEQUENCES, metavar="N",
                    help=f"largest number N^p of models derived (default: {MAX_SEQUENCES}; about 1-5 ms each)")
    tr.add_argument("-o", "--output", type=Path, default=None, metavar="OUT.json",
                    help="file to write (default: SPEC-transition.json beside SPEC)")

    # study -----------------------------------------------------------------
    st = sub.add_parser(
        "study", parents=[common], help="run studies (thesis tables and figures, benchmarks) and report",
        description="Run one study, several, or 'all'.  Each writes DIR/NAME.json, DIR/NAME.md and its "
        "figures; several (or 'all') also write the report DIR/index.md and the self-contained "
        "DIR/index.html with every table beside the thesis's and every figure.  On a terminal a "
        "progress bar counts the studies and their cases.",
    )
    st.add_argument("name", nargs="*", help="study name(s) (see --list), or 'all'")
    st.add_argument("--list", action="store_true", help="list the studies and exit")
    st.add_argument("--out", type=Path, default=Path("out"), help="output folder (default: out)")
    st.add_argument("--quick", action="store_true", help="small, seconds-long versions")
    st.add_argument("--seed", type=_SEED, default=0, help="base random seed (default: 0)")
    st.add_argument("--jobs", type=_POSITIVE_INT, default=1,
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
        if not _INT.fullmatch(s):
            raise ValueError(f"{name} must be integers (e.g. 1,2,4), got {s!r}")
        out.append(_int_text(s, name, minimum))
    return out


@contextmanager
def _busy(desc: str) -> Iterator[None]:
    """Show ``desc`` and the elapsed time on stderr while the block runs (on a terminal only)."""
    from pwaopt import progress

    logger.info("%s ...", desc)
    if not progress.is_enabled():
        yield
        return
    from tqdm.auto import tqdm

    bar = tqdm(total=None, desc=desc, file=sys.stderr, leave=False, bar_format="{desc}: {elapsed} elapsed")
    stop = threading.Event()

    def tick() -> None:
        while not stop.wait(0.5):
            bar.refresh()

    thread = threading.Thread(target=tick, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()
        bar.close()


@dataclass(frozen=True)
class _Record:
    """An input-output record read from a CSV file (``y`` is None without an output column)."""

    u: np.ndarray
    y: np.ndarray | None
    u_cols: list[str]
    path: Path
    label: str

    @property
    def n(self) -> int:
        return int(self.u.shape[0])

    def part(self, start: int, stop: int, what: str) -> _Record:
        return _Record(self.u[start:stop], None if self.y is None else self.y[start:stop], self.u_cols, self.path,
                       f"{self.label}, {what} (samples {start}..{stop - 1})")


def _read_record(path: Path, u_spec: str, y_spec: str | None, *, min_rows: int = 2, u_option: str = "--u",
                 y_option: str = "--y", table: Any = None) -> tuple[_Record, Any]:
    """The input column(s) and the output column of a CSV file, each column chosen once."""
    from pwaopt.io import read_csv, split_columns

    table = table if table is not None else read_csv(path, min_rows=min_rows)
    u_cols = split_columns(u_spec)
    if not u_cols:
        raise ValueError(f"{u_option} needs at least one column")
    roles: dict[str, list[str]] = {u_option: u_cols}
    if y_spec:
        roles[y_option] = [y_spec]
    cols = table.select(roles)
    U = cols[u_option]
    names = [table.columns[table.index(c)] or str(c) for c in u_cols]
    y_name = table.columns[table.index(y_spec)] or str(y_spec) if y_spec else None
    label = f"{path.name} ({','.join(names)}" + (f" -> {y_name})" if y_name else ")")
    rec = _Record(u=U[:, 0] if U.shape[1] == 1 else U, y=cols[y_option][:, 0] if y_spec else None,
                  u_cols=names, path=path, label=label)
    return rec, table


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def _validation_path(args: argparse.Namespace) -> Path | None:
    """The file of the validation record: --validation, else DATA when --validation-u/-y name its columns."""
    if args.validation is not None:
        return args.validation
    if args.validation_u is not None or args.validation_y is not None:
        return args.data
    return None


def _read_records(args: argparse.Namespace, *, min_rows: int) -> tuple[_Record, _Record | None]:
    """The estimation record of DATA and the validation record (or None).

    Raises
    ------
    ValueError
        If the validation record is DATA's own estimation columns again
        (the same file without --validation-u/--validation-y).
    """
    est, table = _read_record(args.data, args.u, args.y, min_rows=min_rows)
    path = _validation_path(args)
    if path is None:
        return est, None
    vu = args.validation_u if args.validation_u is not None else args.u
    vy = args.validation_y if args.validation_y is not None else args.y
    same = _same_file(path, args.data)
    val, vtable = _read_record(path, vu, vy, min_rows=min_rows, u_option="--validation-u",
                               y_option="--validation-y", table=table if same else None)
    if same:
        from pwaopt.io import split_columns

        est_idx = [table.index(c) for c in [*split_columns(args.u), args.y]]
        val_idx = [vtable.index(c) for c in [*split_columns(vu), vy]]
        if est_idx == val_idx:
            raise ValueError(
                f"the validation record is {args.data.name}'s estimation columns again: give the validation "
                "columns with --validation-u COL --validation-y COL (e.g. uVal, yVal), or another file"
            )
    if len(val.u_cols) != len(est.u_cols):
        raise ValueError(f"the validation record has {len(val.u_cols)} input column(s), the estimation record "
                         f"{len(est.u_cols)}")
    return est, val


def _check_varies(rec: _Record, what: str) -> None:
    from pwaopt.exceptions import DataError

    if rec.y is not None and np.ptp(rec.y) == 0:
        raise DataError(f"{rec.label}: the output is constant ({rec.y[0]:g} in every sample): there is nothing "
                        f"to {what} and the Fit (3.27) is undefined")


def _default_beside(path: Path, suffix: str) -> Path:
    return path.with_name(f"{path.stem}{suffix}")


def _outputs(args: argparse.Namespace, main: tuple[str, Path], inputs: dict[str, Path | None],
             extra: dict[str, Path | None] | None = None) -> Any:
    """The command's OutputSet: its main output, any ``extra`` ones and the figure, checked now."""
    from pwaopt.output import OutputSet

    label, path = main
    figure = None if args.no_figure else (args.figure or path.with_suffix(".png"))
    return OutputSet({label: path, **(extra or {}), "--figure": figure}, inputs, figures=["--figure"])


def _new_figure(rows: int = 2) -> tuple[Any, list[Any]]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 2.4 * rows + 0.6))
    axes = [fig.add_subplot(rows, 1, i + 1) for i in range(rows)]
    return fig, axes


def _time(n: int, dt: float | None) -> tuple[np.ndarray, str]:
    """The time axis of ``n`` samples and its label (seconds with ``--dt``, else samples)."""
    return (np.arange(n) * dt, "time (s)") if dt else (np.arange(n), "sample")


def _plot_outputs(ax: Any, y: np.ndarray, curves: list[tuple[np.ndarray, str, str]], title: str,
                  dt: float | None) -> int:
    """Measured ``y`` and model ``curves`` (series, style, label) over the first samples; returns how many."""
    n_show = min(len(y), _FIGURE_SAMPLES)
    t, _ = _time(n_show, dt)
    ax.plot(t, y[:n_show], "k", lw=1, label="measured")
    for series, style, label in curves:
        ax.plot(t, series[:n_show], style, lw=1, label=label)
    ax.set_ylabel("y")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title + (f", first {n_show} of {len(y)} samples" if n_show < len(y) else ""))
    return n_show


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
    from pwaopt.exceptions import DataError
    from pwaopt.io import parse_number

    if values is None:
        return None
    out: list[float | None] = []
    for v in values:
        text = str(v).strip()
        if text.lower() == "none":
            out.append(None)
            continue
        try:
            out.append(parse_number(text, option))
        except DataError as exc:
            raise ValueError(f"{option} takes two numbers LO HI ('none' for no limit on a side): {exc}") from None
    lo, hi = out
    if lo is None and hi is None:
        return None
    if lo is not None and hi is not None and not lo < hi:
        raise ValueError(f"{option} needs LO < HI, got {values[0]} {values[1]}")
    return lo, hi


def _limits_text(limits: Any) -> str:
    lo, hi = limits
    return f"[{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}]"


# --------------------------------------------------------------------------- scores
@dataclass(frozen=True)
class _Scores:
    """One-step and free-run Fit (3.27) and RMS error of a model on a record, over t >= max(na, nb)."""

    n: int
    fit_one: str
    rms_one: str
    fit_sim: str
    rms_sim: str
    rms_sim_value: float
    pred: np.ndarray
    sim: np.ndarray

    def text(self) -> str:
        return (f"one-step {self.fit_one} (RMS {self.rms_one}), free run {self.fit_sim} (RMS {self.rms_sim})")


def _fit_rms(y: np.ndarray, y_hat: np.ndarray) -> tuple[str, str, float]:
    """Fit (3.27) and RMS error texts of ``y_hat`` (NaN where it has no value) against ``y``."""
    from pwaopt.exceptions import DataError
    from pwaopt.metrics import fit_percent, rmse

    if not np.all(np.isfinite(y_hat)):
        return "n/a (diverged)", "diverged", float("inf")
    with np.errstate(over="ignore", invalid="ignore"):
        rms = rmse(y, y_hat)
        try:
            fit = fit_percent(y, y_hat)
            fit_text = f"{fit:.2f} %" if np.isfinite(fit) else "n/a (diverged)"
        except DataError:  # a constant measured output
            fit_text = "n/a (constant output)"
    return fit_text, (f"{rms:.6g}" if np.isfinite(rms) else "overflow"), rms


def _free_run(model: Any, u: Any, y: np.ndarray, what: str) -> np.ndarray:
    """Free run of ``model`` from the first measured outputs of ``y``, its divergence reported once.

    The divergence rule (:func:`pwaopt._validation.divergence_bound`) with the
    measured output as the data: a DivergenceWarning names the first sample
    whose |y| exceeds 1e3 times the largest measured |y|, or, when the
    model's own free run stopped earlier (its bound, from its training data),
    the model's warning is passed on with ``what`` in front.
    """
    from pwaopt._validation import divergence_bound, first_divergence
    from pwaopt.exceptions import DivergenceWarning

    n0 = model.n_start
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sim = model.simulate(u, y[:n0])
    own = [w for w in caught if issubclass(w.category, DivergenceWarning)]
    for w in caught:
        if w not in own:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    finite = np.isfinite(sim)
    stop = int(np.flatnonzero(~finite)[0]) if not finite.all() else None
    bound = divergence_bound(y)
    t = first_divergence(np.where(finite, sim, 0.0), bound)
    if t is not None and (stop is None or t < stop):
        warnings.warn(f"the free run of {what} diverged at sample t={t}: |y| = {abs(sim[t]):.3g} exceeds {bound:.3g} "
                      "(1e3 x the largest measured |y|)", DivergenceWarning, stacklevel=2)
    elif stop is not None:
        text = "; ".join(str(w.message) for w in own) or f"the run stopped at sample t={stop} (not finite)"
        warnings.warn(f"the free run of {what}: {text}", DivergenceWarning, stacklevel=2)
    return sim


def _evaluate(model: Any, rec: _Record, what: str) -> _Scores:
    """Scores of ``model`` on ``rec``; warns (DivergenceWarning) when its free run diverges."""
    n0 = model.n_start
    pred = model.predict(rec.u, rec.y)
    sim = _free_run(model, rec.u, rec.y, f"{what} on {rec.label}")
    f1, r1, _ = _fit_rms(rec.y[n0:], pred[n0:])
    fs, rs, rsv = _fit_rms(rec.y[n0:], sim[n0:])
    return _Scores(n=rec.n, fit_one=f1, rms_one=r1, fit_sim=fs, rms_sim=rs, rms_sim_value=rsv, pred=pred, sim=sim)


def _check_model_size(n_samples: int, N: int, na: int, nb: int, n_u: int, what: str) -> None:
    """Refuse up front a PWARX whose N models have more parameters than the record's regressors allow."""
    from pwaopt._validation import check_samples_per_model
    from pwaopt.exceptions import DataError

    n0 = max(na, nb)
    d = na + nb * n_u + 1
    try:
        check_samples_per_model(max(n_samples - n0, 0), N, d, what=f"{what} ({n_samples} samples, {n0} for start-up)")
    except DataError as exc:
        raise DataError(f"-N {N} with --na {na} --nb {nb}: {exc}") from None


# --------------------------------------------------------------------------- identify
def _select(args: argparse.Namespace, est: _Record, val: _Record | None, Ns: list[int], nas: list[int],
            nbs: list[int], params: dict[str, Any]) -> tuple[Any, _Record | None]:
    """``identify --select``: choose the orders on DATA alone, test them on data the choice has not seen.

    Returns the saved model (the chosen orders refitted on all of DATA) and
    the test record its Fit is to be reported on (None when the test part
    of DATA was scored here already).
    """
    from sklearn.base import clone

    from pwaopt.exceptions import DataError
    from pwaopt.pwarx.selection import select_order
    from pwaopt.studies.report import _md_table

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
    with _busy(f"order selection: {len(Ns) * len(nas) * len(nbs)} candidates"):
        sel = select_order(part.u, part.y, n_models=Ns, na=nas, nb=nbs, criterion=args.criterion,
                           val_fraction=n_choose / part.n, random_state=args.seed, n_jobs=args.jobs, **params)
    cols = ("n_models", "na", "nb", "n_params", "fit_estimation", "fit_one_step", "fit_simulation", "error")
    print(f"order selection: candidates fitted on samples 0..{n_fit - 1} of {est.path.name}, scored on samples "
          f"{n_fit}..{n_fit + n_choose - 1} ({sel.kind} Fit chooses; these scores are the selection scores, "
          "biased upward for the chosen row):")
    print(_md_table([{c: r.get(c) for c in cols} for r in sel.table]))
    for note in sel.notes:
        print(f"note: {note}")
    chosen = sel.model
    print(f"chosen: N={chosen.n_models}, na={chosen.na}, nb={chosen.nb}")
    if val is None:
        test = est.part(T - n_test, T, "test part")
        s = _evaluate(chosen, test, "the chosen model (fitted on the fitting part)")
        print(f"Fit on the test part, samples {T - n_test}..{T - 1} (not used to fit or to choose; the model of "
              f"the chosen orders fitted on samples 0..{n_fit - 1}): {s.text()}")
    with _busy(f"refitting N={chosen.n_models}, na={chosen.na}, nb={chosen.nb} on all {T} samples"):
        model = clone(chosen).fit(est.u, est.y)
    print(f"the saved model is the chosen orders refitted on all {T} samples of {est.path.name}"
          + ("" if val is None else "; the validation record played no part in the choice"))
    return model, val


def _cmd_identify(args: argparse.Namespace) -> int:
    from pwaopt.pwarx import PWARX
    from pwaopt.regressors import arx_regressors

    Ns = _int_list(args.models or ("1,2,4" if args.select else "4"), "-N/--models", 1)
    nas = _int_list(args.na or ("1,2,3" if args.select else "2"), "--na", 0)
    nbs = _int_list(args.nb or ("1,2,3" if args.select else "2"), "--nb", 0)
    if not args.select and max(len(Ns), len(nas), len(nbs)) > 1:
        raise ValueError("lists of N, na or nb need --select (to choose among them)")
    if args.max_memory is not None and args.method not in ("lgm", "lhm"):
        raise ValueError(f"--max-memory bounds the LGM/LHM fit: it does not apply to --method {args.method}")
    limits = _parse_limits(args.output_limits, "--output-limits")
    with _outputs(args, ("-o/--output", args.output),
                  {"DATA.csv": args.data, "the validation file": _validation_path(args)}) as outputs:
        n0 = max(max(nas), max(nbs))
        est, val = _read_records(args, min_rows=n0 + 3)
        _check_varies(est, "identify")
        params: dict[str, Any] = {
            "method": args.method, "classifier": args.classifier, "regressor": args.regressor, "output_limits": limits,
            "method_options": None if args.max_memory is None else {"max_memory": args.max_memory * 1e9},
        }
        start = time.perf_counter()
        if args.select:
            model, val = _select(args, est, val, Ns, nas, nbs, params)
        else:
            n_u = 1 if est.u.ndim == 1 else est.u.shape[1]
            _check_model_size(est.n, Ns[0], nas[0], nbs[0], n_u, est.label)
            with _busy(f"fitting PWARX N={Ns[0]}, na={nas[0]}, nb={nbs[0]} on {est.n} samples"):
                model = PWARX(n_models=Ns[0], na=nas[0], nb=nbs[0], random_state=args.seed, **params).fit(est.u, est.y)
        seconds = time.perf_counter() - start
        print(f"identified PWARX: N={model.n_models}, na={model.na}, nb={model.nb}, method={model.method}, "
              f"classifier={model.classifier}, regressor={model.regressor}"
              + ("" if limits is None else f", output limits {_limits_text(limits)}")
              + f" ({seconds:.1f} s, {est.n} samples)")
        s = _evaluate(model, est, "the identified model")
        print(f"Fit on the estimation data {est.label}: {s.text()}")
        if val is not None:
            v = _evaluate(model, val, "the identified model")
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
            fig, (ax, axm) = _new_figure(2)
            n_show = _plot_outputs(ax, est.y, [(s.pred, "C0", f"one step ({s.fit_one})"),
                                               (s.sim, "C1--", f"free run ({s.fit_sim})")],
                                   f"PWARX N={model.n_models}, na={model.na}, nb={model.nb}: {est.label}", args.dt)
            t, xlabel = _time(n_show, args.dt)
            axm.step(t, modes[:n_show], "C2", where="post", lw=0.8)
            axm.set_ylabel("mode (one step)")
            axm.set_xlabel(xlabel)
            outputs.stage_figure("--figure", fig)
        print("wrote " + ", ".join(str(p) for p in outputs.commit()))
        return 0


# --------------------------------------------------------------------------- refine
def _cmd_refine(args: argparse.Namespace) -> int:
    from pwaopt.pwarx.refine import refine
    from pwaopt.pwarx.smooth import SmoothPWARX

    if args.patience is not None and _validation_path(args) is None:
        raise ValueError("--patience needs a validation record (early stopping is on held-out data)")
    bounds = _parse_limits(args.output_bounds, "--output-bounds")
    out = args.output or _default_beside(args.model, "-refined.json")
    with _outputs(args, ("-o/--output", out),
                  {"MODEL.json": args.model, "DATA.csv": args.data, "the validation file": _validation_path(args)},
                  {"--hard": args.hard}) as outputs:
        model = _load_model(args.model, smooth=True)
        n0 = model.n_start
        est, val = _read_records(args, min_rows=n0 + 2)
        for rec in (est, val):
            if rec is not None and len(rec.u_cols) != model.n_u_:
                raise ValueError(f"{rec.label}: {len(rec.u_cols)} input column(s) but {args.model.name} "
                                 f"has {model.n_u_} input(s)")
        if args.segments is not None and args.segments > est.n - n0:
            raise ValueError(f"--segments must be at most the {est.n - n0} simulated samples of {args.data.name}, "
                             f"got {args.segments}")
        with _busy(f"refining on {est.n} samples (IPOPT, at most {args.max_iter} iterations)"):
            res = refine(model, est.u, est.y, temperature=args.temperature, segments=args.segments, reg=args.reg,
                         output_bounds=bounds, max_iter=args.max_iter, hessian=args.hessian,
                         validation=None if val is None else (val.u, val.y), patience=args.patience)
        refined, start = res.model, res.start
        hard_before, hard_after = start.to_pwarx(), res.pwarx
        kind = "SmoothPWARX" if isinstance(model, SmoothPWARX) else "PWARX"
        print(f"refined {kind} {args.model.name} (N={refined.n_models}, na={refined.na}, nb={refined.nb}) on "
              f"{args.data.name} ({est.n} samples): temperature {res.temperature:g}, {res.segments} segment(s), "
              f"reg {args.reg:g}, {args.hessian} Hessian" + ("" if bounds is None else
                                                              f", output bounds {_limits_text(bounds)}"))
        print(f"IPOPT: {res.status}, {res.iterations} iterations, {res.seconds:.1f} s"
              + (f", stopped early (--patience {args.patience})" if res.stopped_early else ""))
        print(f"cost J: {res.initial_cost:.6g} -> {res.final_cost:.6g}"
              + ("" if res.accepted else " (no improvement: the starting model is kept)"))
        panels = []
        for rec, name in ((est, args.data.name), (val, None if val is None else val.path.name)):
            if rec is None:
                continue
            s0 = _evaluate(start, rec, "the starting model")
            s1 = _evaluate(refined, rec, "the refined model")
            h0 = _evaluate(hard_before, rec, "the starting model's hard limit")
            h1 = _evaluate(hard_after, rec, "the refined model's hard limit" + (" (--hard)" if args.hard else ""))
            line = (f"free-run RMS on {name}: {s0.rms_sim} -> {s1.rms_sim} (hard limit: {h0.rms_sim} -> {h1.rms_sim})")
            if rec is val:
                chosen = "the start" if res.best_iteration < 0 else f"iterate {res.best_iteration}"
                line += f"; kept {chosen}, the best on it"
            print(line)
            print(f"  refined model on {rec.label}: {s1.text()}")
            print(f"  its hard limit on {rec.label}: {h1.text()}")
            panels.append((rec, s0, s1))
        outputs.stage_with("-o/--output", refined.save)
        if args.hard is not None:
            outputs.stage_with("--hard", hard_after.save)
        if "--figure" in outputs:
            fig, axes = _new_figure(len(panels))
            for k, (ax, (rec, s0, s1)) in enumerate(zip(axes, panels)):
                _plot_outputs(ax, rec.y, [(s0.sim, "C1--", f"free run before (RMS {s0.rms_sim})"),
                                          (s1.sim, "C0", f"free run after (RMS {s1.rms_sim})")],
                              ("refinement of " + args.model.name + ": " if k == 0 else "validation: ") + rec.label,
                              args.dt)
            axes[-1].set_xlabel(_time(1, args.dt)[1])
            fig.tight_layout()
            outputs.stage_figure("--figure", fig)
        print("wrote " + ", ".join(str(p) for p in outputs.commit()))
        return 0


# --------------------------------------------------------------------------- simulate / predict
def _cmd_simulate_predict(args: argparse.Namespace) -> int:
    from pwaopt.io import read_csv, write_csv

    simulate = args.command == "simulate"
    out = args.output or _default_beside(args.data, f"-{args.command}.csv")
    with _outputs(args, ("-o/--output", out), {"MODEL.json": args.model, "DATA.csv": args.data}) as outputs:
        model = _load_model(args.model, smooth=True)
        n0 = model.n_start
        table = read_csv(args.data, min_rows=n0 + 1)
        y_col = args.y
        if simulate and y_col is None:
            y_col = "y" if "y" in table.columns else None
        rec, _ = _read_record(args.data, args.u, y_col, table=table)
        y = rec.y
        if simulate:
            if y is not None:
                if args.y_init is not None:
                    raise ValueError("--y-init is for data without an output column: the free run starts from the "
                                     f"first {n0} measured outputs of {rec.label}")
                y_model = _free_run(model, rec.u, y, f"{args.model.name} on {rec.label}")
            else:
                if args.y_init is not None:
                    y0 = np.array([_number_text(s, "--y-init") for s in args.y_init.split(",")])
                else:
                    y0 = np.zeros(n0)
                    print(f"note: no output column: the first {n0} outputs are taken as 0 (see --y-init)",
                          file=sys.stderr)
                y_model = model.simulate(rec.u, y0)
            label, kind = "y_simulated", "simulation"
        else:
            y_model = model.predict(rec.u, y)
            label, kind = "y_predicted", "one-step"
        cols: dict[str, Any] = {"t": np.arange(len(y_model))}
        U = np.asarray(rec.u).reshape(len(y_model), -1)
        for j, c in enumerate(rec.u_cols):
            cols[c or f"u{j}"] = U[:, j]
        if y is not None:
            cols["y"] = y
        cols[label] = y_model
        title = f"{args.command} of {args.model.name} on {rec.label}"
        if y is not None:
            fit, rms, _ = _fit_rms(y[n0:], y_model[n0:])
            print(f"Fit ({kind}, 3.27): {fit} (RMS {rms}) over samples {n0}..{len(y) - 1} of {len(y)}")
            title += f": Fit {fit}"
        outputs.stage_with("-o/--output", lambda p: write_csv(p, cols))
        if "--figure" in outputs:
            fig, (ax, axu) = _new_figure(2)
            t, xlabel = _time(len(y_model), args.dt)
            if y is not None:
                ax.plot(t, y, "k", lw=1, label="measured")
            ax.plot(t, y_model, "C1--" if simulate else "C0", lw=1, label=label.replace("_", " "))
            ax.set_ylabel("y")
            ax.legend(loc="upper right", fontsize=8)
            ax.set_title(title)
            axu.plot(t, U, lw=0.8)
            axu.set_ylabel("u")
            axu.set_xlabel(xlabel)
            outputs.stage_figure("--figure", fig)
        print("wrote " + ", ".join(str(p) for p in outputs.commit()))
        return 0


# --------------------------------------------------------------------------- control
def _reference_file(spec: str) -> Path | None:
    """The CSV file of a ``FILE.csv:COLUMN`` reference, else None."""
    kind = spec.strip().partition(":")[0]
    return Path(kind) if kind.lower().endswith(".csv") else None


def parse_reference(spec: str, steps: int) -> np.ndarray:
    """The reference of a ``--reference`` SPEC (see ``pwaopt control --help``).

    Parameters
    ----------
    spec : str
        ``"4.21"`` (a named reference of :mod:`pwaopt.signals`),
        ``"square:AMP:PERIOD"``, ``"sine:AMP:PERIOD"``, ``"const:VALUE"`` or
        ``"FILE.csv:COLUMN"``.  Numbers are parsed strictly (as data cells).
    steps : int
        Length of a generated reference.

    Raises
    ------
    ValueError
        On an unknown or malformed SPEC (DataError for a bad CSV file).
    """
    from pwaopt import signals
    from pwaopt.exceptions import DataError
    from pwaopt.io import parse_number, read_csv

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
        nums = [parse_number(p, f"--reference {spec!r}") for p in parts]
    except DataError:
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
    from pwaopt._validation import check_limit, format_bytes
    from pwaopt.limits import BYTES_PER_STEP

    if _reference_file(args.reference) is None:
        check_limit(args.steps, args.max_steps,
                    f"--steps {args.steps} (a run of about {format_bytes(args.steps * BYTES_PER_STEP)})",
                    "--max-steps N")
    if args.u_bounds is not None and not args.u_bounds[0] < args.u_bounds[1]:
        raise ValueError(f"--u-bounds needs LO < HI, got {args.u_bounds[0]:g} {args.u_bounds[1]:g}")
    if args.y_bounds is not None and not args.y_bounds[0] < args.y_bounds[1]:
        raise ValueError(f"--y-bounds needs LO < HI, got {args.y_bounds[0]:g} {args.y_bounds[1]:g}")
    one_step_solvers = ("exact", "ipopt", "qp")
    if args.horizon is None:
        for flag, value in (("--y-bounds", args.y_bounds), ("--time-limit", args.time_limit),
                            ("--oracle", args.oracle or None), ("--rho", args.rho or None)):
            if value is not None:
                raise ValueError(f"{flag} needs --horizon H (predictive control)")
        if args.solver not in (None, *one_step_solvers):
            raise ValueError(f"--solver {args.solver} is a predictive solver: give --horizon H, or use one of "
                             f"{', '.join(one_step_solvers)} for Method IV")
    elif args.solver in ("exact", "qp"):
        raise ValueError(f"--solver {args.solver} is Method IV's; with --horizon use enumerate, milp, miqp, "
                         "ipopt, fatrop or sqp")
    out = args.output or _default_beside(args.model, "-control.csv")
    inputs = {"MODEL.json": args.model, "the --reference file": _reference_file(args.reference)}
    with _outputs(args, ("-o/--output", out), inputs) as outputs:
        methods = [m.strip() for m in args.method.split(",") if m.strip()]
        if not methods:
            raise ValueError("--method needs at least one of I, II, III, IV, V")

        from pwaopt import models
        from pwaopt.control import OneStepAhead
        from pwaopt.control.closed_loop import closed_loop
        from pwaopt.io import write_csv
        from pwaopt.studies.report import _md_table

        model = _load_model(args.model)
        plant = models.get(args.plant)
        reference = parse_reference(args.reference, args.steps)
        rows, runs = [], {}
        u_bounds = None if args.u_bounds is None else tuple(args.u_bounds)
        controllers: list[tuple[str, str, Any]] = []  # (key, table label, controller)
        if args.horizon is None:
            solver = args.solver or "exact"
            for method in methods:
                label = method + (f" ({solver})" if method == "IV" else "")
                controllers.append((method, label, OneStepAhead(model, method=method, solver=solver, lam=args.lam,
                                                                u_bounds=u_bounds, rate_limit=args.rate_limit)))
        else:
            from pwaopt.control import OracleNMPC, PredictiveControl

            solver = args.solver or "enumerate"
            kw = {"lam": args.lam, "rho": args.rho, "u_bounds": u_bounds, "rate_limit": args.rate_limit,
                  "y_bounds": None if args.y_bounds is None else tuple(args.y_bounds), "preview": reference}
            controllers.append((f"H{args.horizon}", f"H = {args.horizon} ({solver})",
                                PredictiveControl(model, horizon=args.horizon, solver=solver,
                                                  time_limit=args.time_limit, **kw)))
            if args.oracle:
                controllers.append(("oracle", f"oracle NMPC, H = {args.horizon}",
                                    OracleNMPC(plant, horizon=args.horizon, **kw)))
        for method, label, ctrl in controllers:
            with _busy(f"closed loop, {label}: {len(reference)} steps"):
                res = closed_loop(plant, ctrl, reference, noise=args.noise, random_state=args.seed,
                                  max_steps=args.max_steps)
            runs[method] = res
            e = res.error[1:]
            ran = len(reference) if res.diverged_at is None else res.diverged_at  # steps the controller ran
            with np.errstate(over="ignore", invalid="ignore"):
                rows.append({
                    "method": label,
                    "steps": len(reference),
                    "error variance": res.tracking_error_variance(),
                    "RMS error": float(np.sqrt(np.mean(e**2))),
                    "max abs error": float(np.max(np.abs(e))),
                    "max abs u": float(np.max(np.abs(res.u[:ran]))) if ran else float("nan"),
                    "mode switches": int(np.count_nonzero(np.diff(res.mode[:ran]))),
                    "fallback steps": res.n_infeasible,
                    "diverged at": "-" if res.diverged_at is None else res.diverged_at,
                    "ms per step": 1e3 * res.mean_step_seconds,
                })
        print(f"closed loop: plant {args.plant}, model {args.model.name} (N={model.n_models}), "
              f"reference {args.reference}, lambda={args.lam:g}, noise std {args.noise:g}")
        print(_md_table(rows))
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
            fig, (ax, axu, axm) = _new_figure(3)
            t, xlabel = _time(len(reference), args.dt)
            ax.plot(t, reference, "k", lw=1.2, label="reference")
            for k, (method, res) in enumerate(runs.items()):
                ax.plot(t, res.y, f"C{k}", lw=1, label=f"y, {method if args.horizon else 'Method ' + method}")
                axu.plot(t, res.u, f"C{k}", lw=0.8)
                axm.step(t, res.mode, f"C{k}", where="post", lw=0.8)
            ax.set_ylabel("y")
            ax.legend(loc="upper right", fontsize=8)
            kind = "One-step-ahead" if args.horizon is None else f"Predictive (H = {args.horizon})"
            ax.set_title(f"{kind} control of {args.plant} with {args.model.name}")
            axu.set_ylabel("u")
            axm.set_ylabel("mode")
            axm.set_xlabel(xlabel)
            outputs.stage_figure("--figure", fig)
        print("wrote " + ", ".join(str(p) for p in outputs.commit()))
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

    from pwaopt.exceptions import DataError, SizeLimitError
    from pwaopt.io import read_json
    from pwaopt.output import OutputSet

    out = args.output or _default_beside(args.spec, "-transition.json")
    with OutputSet({"-o/--output": out}, {"SPEC.json": args.spec}) as outputs:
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
        from pwaopt.transition import transition_models

        try:
            tms = transition_models(As, Bs, C, symbolic=symbolic, max_sequences=args.max_sequences)
        except SizeLimitError:
            raise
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
        outputs.stage_text("-o/--output", json.dumps(doc, indent=1) + "\n")
        print("wrote " + ", ".join(str(p) for p in outputs.commit()))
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
            for verdict in doc.get("verdicts", []):
                print(f"verdict: {verdict['sentence']}")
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
              + (f"  verdicts: {row['verdicts']}" if row["verdicts"] else "")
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
