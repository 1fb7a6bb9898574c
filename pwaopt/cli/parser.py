"""The argument parser of ``pwaopt``: every command, option and help text, nothing run.

Building it imports no heavy module: the ``identify --classifier`` choices
(:func:`pwaopt.classifiers.names`) are looked up only when the option is
given or its help is shown (:class:`RegistryChoices`).
"""

from __future__ import annotations

import argparse
import importlib
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from pwaopt.cli.options import POSITIVE_INT, SEED, float_type, int_type

__all__ = ["SELECT_SPLIT", "Parser", "RegistryChoices", "build_parser"]

#: Shares of DATA that ``identify --select`` uses without a validation record:
#: the first 60 % to fit the candidates, the next 20 % to choose among them,
#: the last 20 % to test the chosen orders (a third split no choice has seen).
SELECT_SPLIT = (0.6, 0.2, 0.2)



class RegistryChoices:
    """The ``names()`` of a registry module as argparse ``choices``, imported on first use.

    argparse only tests membership (an option given) and iterates (help,
    an invalid choice), so ``pwaopt --help`` and the other commands never
    import the registry (scikit-learn, for the classifiers).
    """

    def __init__(self, module: str) -> None:
        self._module = module
        self._names: tuple[str, ...] | None = None

    def _load(self) -> tuple[str, ...]:
        if self._names is None:
            self._names = tuple(importlib.import_module(self._module).names())
        return self._names

    def __contains__(self, name: object) -> bool:
        return name in self._load()

    def __iter__(self) -> Iterator[str]:
        return iter(self._load())


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line, like every other error of the CLI.

    Negative numbers in exponent form (``--u-bounds -1e1 1e1``) and comma-separated lists that start with
    one (``--y-init -1e-1,0.2``) are values, as ``-10`` is (argparse's own rule knows only ``-10`` and
    ``-.5`` and took the others for options).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        number = r"(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?"
        # a number, or a comma-separated list of them (--y-init -0.1,0.2), that starts with a minus
        self._negative_number_matcher = re.compile(rf"^-{number}(,\s*[+-]?{number})*$")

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
    p.add_argument("--dt", type=float_type(0.0, strict=True), default=None, metavar="SECONDS",
                   help="sampling time: the figures' time axes in seconds (default: in samples)")


def build_parser() -> argparse.ArgumentParser:
    from pwaopt import __version__
    from pwaopt.limits import BYTES_PER_STEP, MAX_HORIZON, MAX_MEMORY, MAX_SEQUENCES, MAX_STEPS
    from pwaopt.signals import NAMED_REFERENCES

    common = _common()
    parser = Parser(
        prog="pwaopt",
        parents=[common],
        description="Identification and control of switched and nonlinear systems with PWARX models "
        "(Lai Chow Yin, NUS 2011). Data files are CSV with a header row; models are JSON.",
        epilog="Run 'pwaopt COMMAND --help' for the options of a command; docs/cli.md has a worked session.",
    )
    parser.add_argument("--version", action="version", version=f"pwaopt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)

    # demo ------------------------------------------------------------------
    demo = sub.add_parser(
        "demo", parents=[common], help="run the main job end to end and save a figure",
        description="The main job on nonlinear system 2 (3.28): identify it as two PWARX models (N=4, "
        "LHM + MLP classifier; Classifier I on x(t) and Classifier II on x~(t)) from a uniform random "
        "input, track the reference (4.21) with the one-step-ahead controller under Methods I, IV "
        "(exact) and V, print the tracking table and save the figure OUT/demo.png.")
    demo.add_argument("--out", type=Path, default=Path("pwaopt-demo"), help="output folder (default: pwaopt-demo)")
    demo.add_argument("--seed", type=SEED, default=0, help="random seed (default: 0)")

    # identify --------------------------------------------------------------
    ide = sub.add_parser(
        "identify", parents=[common], help="fit a PWARX model to input-output data in a CSV file",
        description="Identify a PWARX model in two steps (thesis chapter 3): the N local ARX models by "
        "LGM/LHM, then a classifier of the regressor space, by default followed by the joint refinement of "
        "both (--refinement).  Prints the one-step and free-run Fit (3.27) "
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
    ide.add_argument("--classifier", default=None, choices=RegistryChoices("pwaopt.classifiers"), metavar="KIND",
                     help="second step, a classifier of pwaopt.classifiers: %(choices)s (default: the library's "
                     "DEFAULT_CLASSIFIER of pwaopt.pwarx.params; the line 'identified PWARX' names it)")
    ide.add_argument("--regressor", default="standard", choices=("standard", "modified"),
                     help="classifier input: 'standard' x(t) (Classifier I, for Methods I-IV) or 'modified' "
                     "x~(t) without u(t) (Classifier II, for control Method V) (default: standard)")
    ide.add_argument("--refinement", default="joint", choices=("none", "cost-sensitive", "joint"),
                     help="after the two steps: 'joint' refines partition and submodels together "
                     "(pwaopt.pwarx.joint), 'none' keeps the thesis's two steps alone, 'cost-sensitive' the two "
                     "steps with labels cleaned by their neighbours and weighted by their misclassification "
                     "cost (default: joint)")
    ide.add_argument("--select", action="store_true",
                     help="choose N, na, nb over the lists given (pwaopt.pwarx.selection.select_order) on DATA "
                     "alone: candidates fitted on its first part, chosen on the next; the chosen orders are "
                     "tested on data the choice has not seen (the validation record, else the last 20%% of "
                     "DATA) and the saved model is refitted on all of DATA")
    ide.add_argument("--criterion", default="one-step", choices=("one-step", "simulation", "product"),
                     help="--select criterion: one-step or free-run Fit on the choosing part, or 'product' (both "
                     "errors multiplied: a free run damped towards the mean does not win) (default: one-step)")
    ide.add_argument("--holdout", default="last", choices=("last", "both-ends"),
                     help="--select: score the candidates on the choosing part only ('last'), or also fit them "
                     "on the rest of the fitting and choosing parts and score them on their first samples, "
                     "averaging the two ('both-ends': twice the fits) (default: last)")
    ide.add_argument("--partitions", action="store_true",
                     help="with --select, also choose the partition family: the defaults' polyhedral regions "
                     "with the joint refinement, the thesis's MLP regions in two steps, or three convex pieces "
                     "per mode (pwaopt.pwarx.selection.PARTITION_GRID; --classifier/--refinement set the first)")
    ide.add_argument("--validation", type=Path, default=None, metavar="VAL.csv",
                     help="validation record (columns --validation-u/--validation-y, by default --u/--y)")
    ide.add_argument("--output-limits", nargs=2, default=None, metavar=("LO", "HI"),
                     help="known output saturation (e.g. a tank overflowing at 10): predictions and free "
                     "runs are clipped to [LO, HI] and targets at a limit are left out of the fit; "
                     "'none' for no limit on that side, e.g. --output-limits none 10 (default: no limits)")
    ide.add_argument("--seed", type=SEED, default=0, help="random seed (default: 0)")
    ide.add_argument("--jobs", type=POSITIVE_INT, default=1, help="processes for --select (default: 1)")
    ide.add_argument("--max-memory", type=float_type(0.0, strict=True), default=None, metavar="GB",
                     help=f"limit of the LGM/LHM memory estimate, in GB (default: {MAX_MEMORY / 1e9:g})")
    ide.add_argument("--sweeps", type=POSITIVE_INT, default=None, metavar="S",
                     help="largest number of LGM/LHM sweeps per random start (their max_iter; default: 100)")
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
    ref.add_argument("--temperature", type=float_type(0.0, strict=True), default=None, metavar="T",
                     help="softmax temperature > 0 of the gate (default: the model's own for a SmoothPWARX "
                     "file, 1 for a PWARX file); smaller keeps the smooth model closer to its hard limit")
    ref.add_argument("--reg", type=float_type(0.0), default=1e-4, metavar="R",
                     help="weight of ||p - p_start||^2, the pull toward the starting model (default: 1e-4)")
    ref.add_argument("--segments", type=POSITIVE_INT, default=None, metavar="K",
                     help="multiple-shooting segments, 1 = single shooting (default: about one per 64 samples)")
    ref.add_argument("--max-iter", type=POSITIVE_INT, default=300, metavar="M",
                     help="IPOPT iteration limit (default: 300)")
    ref.add_argument("--hessian", default="limited-memory", choices=("limited-memory", "exact"),
                     help="IPOPT's L-BFGS approximation or CasADi's exact Hessian (default: limited-memory)")
    ref.add_argument("--output-bounds", nargs=2, default=None, metavar=("LO", "HI"),
                     help="constraints LO <= y_sim(t) <= HI on the simulated outputs; 'none' for no bound "
                     "on that side (default: none)")
    ref.add_argument("--patience", type=POSITIVE_INT, default=None, metavar="P",
                     help="with a validation record: stop after P iterations without a held-out improvement "
                     "(default: run to --max-iter, still returning the best iterate)")
    ref.add_argument("--max-work", type=float_type(0.0, strict=True), default=None, metavar="W",
                     help="largest work of one IPOPT iteration (CasADi instructions per step x steps x Jacobian "
                     "sweeps) accepted before any work (default: 1e8, about two minutes per refinement)")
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
               "A free run is reported as diverged (a warning naming the first sample) when it leaves 1e3 "
               "times the largest measured |y| (with --y) or the model's own bound, stored in its file: 1e3 "
               "times the largest |y| of its training data (of its initial outputs, at least 1, for a model "
               "that never saw data); the rest of the run is then NaN." if name == "simulate" else ""),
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
    ctl.add_argument("--reference", required=True, metavar="SPEC", help=(
        "desired output: a thesis reference of pwaopt.signals by equation number (" + ", ".join(NAMED_REFERENCES)
        + "), 'square:AMP:PERIOD' (levels +-AMP, PERIOD samples), 'sine:AMP:PERIOD', "
        "'const:VALUE', or 'FILE.csv:COLUMN' (a column of a CSV file; its length sets --steps)"))
    ctl.add_argument("--method", default=None,
                     help="how the mode is chosen: I, II, III, IV or V, or a list such as IV,V (default: IV); "
                     "one-step-ahead control only (not with --horizon)")
    ctl.add_argument("--solver", default=None,
                     choices=("exact", "ipopt", "qp", "milp", "miqp", "enumerate", "fatrop", "sqp"),
                     help="Method IV's solver: exact (default), ipopt, qp; with --horizon the predictive "
                     "solver: enumerate (default; exact, quadratic cost), milp (exact, 1-norm cost, HiGHS), "
                     "miqp (exact, Bonmin), ipopt, fatrop or sqp (smooth-model NLP)")
    ctl.add_argument("--horizon", type=POSITIVE_INT, default=None, metavar="H",
                     help="predictive control over H steps (pwaopt.control.PredictiveControl) instead of the "
                     "one-step methods; the reference is previewed")
    ctl.add_argument("--max-horizon", type=POSITIVE_INT, default=MAX_HORIZON, metavar="H",
                     help=f"longest horizon accepted (default: {MAX_HORIZON}; the problem grows with the horizon)")
    ctl.add_argument("--max-memory", type=float_type(0.0, strict=True), default=MAX_MEMORY / 1e9, metavar="GB",
                     help="limit of the enumeration's memory estimate, in GB (default: "
                     f"{MAX_MEMORY / 1e9:g}; its dense QPs grow with the cube of the horizon)")
    ctl.add_argument("--rate-limit", type=float_type(0.0, strict=True), default=None, metavar="DU",
                     help="maximum |u(t) - u(t-1)| (both kinds of controller)")
    ctl.add_argument("--y-bounds", type=float_type(), nargs=2, default=None, metavar=("LO", "HI"),
                     help="output bounds of the predictions (--horizon only)")
    ctl.add_argument("--rho", type=float_type(0.0), default=0.0,
                     help="weight of the input increments (--horizon only; default: 0)")
    ctl.add_argument("--time-limit", type=float_type(0.0, strict=True), default=None, metavar="S",
                     help="seconds per solve (--horizon only); a time-out without a solution uses the "
                     "fallback, counted in the table's fallback steps")
    ctl.add_argument("--oracle", action="store_true",
                     help="also run the oracle NMPC on the true plant (same horizon, cost and bounds)")
    ctl.add_argument("--lam", type=float_type(0.0), default=0.0, help="input weight lambda of (4.10) (default: 0)")
    ctl.add_argument("--u-bounds", type=float_type(), nargs=2, default=None, metavar=("LO", "HI"),
                     help="input bounds")
    ctl.add_argument("--steps", type=int_type(2), default=200, help="samples of a named reference (default: 200)")
    ctl.add_argument("--max-steps", type=POSITIVE_INT, default=MAX_STEPS, metavar="N",
                     help=f"longest run accepted (default: {MAX_STEPS}; a run holds about {BYTES_PER_STEP} bytes per "
                     "step and input)")
    ctl.add_argument("--noise", type=float_type(0.0), default=0.0, help="measurement noise std (default: 0)")
    ctl.add_argument("--seed", type=SEED, default=0, help="seed of the noise and random switching (default: 0)")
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
    tr.add_argument("--max-sequences", type=POSITIVE_INT, default=MAX_SEQUENCES, metavar="N",
                    help=f"largest number N^p of models derived (default: {MAX_SEQUENCES}; about 1-5 ms each for p <= 8, more for larger p)")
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
    st.add_argument("--seed", type=SEED, default=0, help="base random seed (default: 0)")
    st.add_argument("--jobs", type=POSITIVE_INT, default=1,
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

