"""The one place where CasADi solvers are built: ``nlpsol``, ``conic``, ``qpsol`` and ``rootfinder`` with the house defaults.

Every CasADi solver of pwaopt is created by :func:`nlp_solver`,
:func:`conic_solver`, :func:`qp_solver` or :func:`root_solver`.  They

* check that the CasADi build has the plugin (:func:`has_plugin`,
  :func:`check_plugin`), so an unknown or missing plugin is a
  :class:`~pwaopt.solvers.SolverError` that names it, not a CasADi traceback;
* merge the house defaults of the plugin (:data:`HOUSE_OPTIONS`: the solver
  is silent) under the caller's options, which always win;
* translate CasADi's ``RuntimeError`` at construction (an unknown option, a
  malformed problem) into a :class:`~pwaopt.solvers.SolverError` naming the
  solver function and the plugin.

Options may be given flat (``"ipopt.max_iter": 100``) or nested
(``"ipopt": {"max_iter": 100}``), as CasADi accepts both; they are merged in
the nested form, which CasADi reads identically.

This module imports no pwaopt code.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator, Mapping
from typing import Any

import casadi as ca
from pwaopt.solvers._errors import SolverError

__all__ = [
    "HOUSE_OPTIONS",
    "KINDS",
    "check_plugin",
    "conic_solver",
    "has_plugin",
    "merge_options",
    "nlp_solver",
    "qp_solver",
    "quiet_stdout",
    "root_solver",
    "solver_stats",
]

#: Solver families: CasADi's ``nlpsol`` plugins, its ``conic`` (= ``qpsol``) plugins and its ``rootfinder`` plugins.
KINDS: tuple[str, ...] = ("nlpsol", "conic", "rootfinder")

#: Defaults of each plugin, merged under the caller's options: every solver is silent.
HOUSE_OPTIONS: dict[str, dict[str, Any]] = {
    "ipopt": {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}},
    "bonmin": {"print_time": False, "bonmin": {"print_level": 0, "sb": "yes", "bb_log_level": 0,
                                               "nlp_log_level": 0}},
    "fatrop": {"print_time": False, "fatrop": {"print_level": 0}},
    "sqpmethod": {"print_time": False, "print_header": False, "print_iteration": False, "print_status": False},
    "highs": {"highs": {"output_flag": False}},
}


def has_plugin(kind: str, plugin: str) -> bool:
    """Whether this CasADi build has the solver plugin ``plugin`` of ``kind`` ("nlpsol" or "conic").

    Raises
    ------
    ValueError
        If ``kind`` is not one of :data:`KINDS`.
    TypeError
        If ``plugin`` is not a string.
    """
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    if not isinstance(plugin, str):
        raise TypeError(f"plugin must be a str, got {type(plugin).__name__}")
    try:
        has = {"nlpsol": ca.has_nlpsol, "conic": ca.has_conic, "rootfinder": ca.has_rootfinder}[kind]
        return bool(has(plugin))
    except RuntimeError:
        return False


def check_plugin(kind: str, plugin: str) -> None:
    """Raise :class:`SolverError` if this CasADi build lacks the plugin ``plugin`` of ``kind``."""
    if not has_plugin(kind, plugin):
        raise SolverError(f"this CasADi build has no {kind} plugin {plugin!r}; choose another solver")


def _deep_merge(base: Mapping[str, Any], update: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` updated by ``update``, sub-dictionaries merged key by key at every depth (neither modified)."""
    out = dict(base)
    for key, value in update.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def _nested(options: Mapping[str, Any]) -> dict[str, Any]:
    """``options`` with flat keys ``"a.b.c"`` moved into nested dictionaries ``{"a": {"b": {"c": ...}}}``."""
    out: dict[str, Any] = {}
    for key, value in options.items():
        head, dot, rest = key.partition(".")
        if dot:
            value, key = _nested({rest: value}), head
        elif isinstance(value, Mapping):
            value = _nested(value)
        out = _deep_merge(out, {key: value})
    return out


def merge_options(defaults: Mapping[str, Any], options: Mapping[str, Any] | None) -> dict[str, Any]:
    """``defaults`` updated by ``options``, plugin sub-dictionaries merged key by key at every depth.

    Both may use flat (``"ipopt.tol"``, ``"qpsol_options.osqp.eps_abs"``) or nested
    (``{"ipopt": {"tol": ...}}``) keys; the result is nested.  Neither argument is modified.
    """
    return _deep_merge(_nested(defaults), _nested(options or {}))


def _build(kind: str, factory: Any, name: str, plugin: str, problem: Any,
           options: Mapping[str, Any] | None) -> ca.Function:
    check_plugin(kind, plugin)
    opts = merge_options(HOUSE_OPTIONS.get(plugin, {}), options)
    try:
        return factory(name, plugin, problem, opts)
    except RuntimeError as exc:
        raise SolverError(f"{kind} plugin {plugin!r} could not build the solver {name!r}: {exc}") from None


def nlp_solver(name: str, plugin: str, nlp: Mapping[str, Any], options: Mapping[str, Any] | None = None
               ) -> ca.Function:
    """``casadi.nlpsol(name, plugin, nlp, options)`` with the house defaults of ``plugin``.

    Parameters
    ----------
    name : str
        Name of the CasADi solver function.
    plugin : str
        An ``nlpsol`` plugin: ``"ipopt"``, ``"bonmin"``, ``"fatrop"``, ``"sqpmethod"``, ...
    nlp : dict
        ``{"x": ..., "f": ..., "g": ..., "p": ...}`` (SX or MX expressions).
    options : dict, optional
        Solver options; they override :data:`HOUSE_OPTIONS`.

    Returns
    -------
    casadi.Function

    Raises
    ------
    SolverError
        If the plugin is missing or CasADi refuses the problem or an option.
    """
    return _build("nlpsol", ca.nlpsol, name, plugin, dict(nlp), options)


def conic_solver(name: str, plugin: str, sparsity: Mapping[str, Any], options: Mapping[str, Any] | None = None
                 ) -> ca.Function:
    """``casadi.conic(name, plugin, sparsity, options)`` (a QP/LP/MILP of given sparsity) with the house defaults.

    ``sparsity`` is ``{"h": Sparsity, "a": Sparsity}``; the matrices are inputs of each call.
    Raises :class:`SolverError` as :func:`nlp_solver` does.
    """
    return _build("conic", ca.conic, name, plugin, dict(sparsity), options)


def qp_solver(name: str, plugin: str, qp: Mapping[str, Any], options: Mapping[str, Any] | None = None
              ) -> ca.Function:
    """``casadi.qpsol(name, plugin, qp, options)`` (a QP given by expressions ``x``, ``f``, ``g``) with the house defaults.

    Raises :class:`SolverError` as :func:`nlp_solver` does.
    """
    return _build("conic", ca.qpsol, name, plugin, dict(qp), options)


def root_solver(name: str, plugin: str, residual: ca.Function, options: Mapping[str, Any] | None = None
                ) -> ca.Function:
    """``casadi.rootfinder(name, plugin, residual, options)``: solves ``residual(x, p) = 0`` for ``x``.

    ``plugin`` is a ``rootfinder`` plugin (``"newton"``, ``"kinsol"``, ``"fast_newton"``, ``"nlpsol"``).
    Raises :class:`SolverError` as :func:`nlp_solver` does.
    """
    return _build("rootfinder", ca.rootfinder, name, plugin, residual, options)


@contextlib.contextmanager
def quiet_stdout() -> Iterator[None]:
    """Send the C-level standard output to /dev/null for the duration of a solve.

    Bonmin's branch-and-bound messages (``NLP0012I``, ``NLP0014I ...``) ignore
    its log-level options (the house defaults set them all to 0) and are
    written by C++ code straight to file descriptor 1; library code must not
    print, so the descriptor (and Python's ``sys.stdout``, through which
    CasADi's Python module prints) is redirected and restored.  The C library's
    buffer is flushed before the descriptor is restored: written to a pipe or
    a file, the messages sit in that buffer and would reach the real output
    later.
    """
    sys.stdout.flush()
    _flush_c_stdio()  # what was buffered before the block belongs to the real output
    saved = os.dup(1)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
        # CasADi's Python module prints through sys.stdout, which need not be descriptor 1 (a captured test)
        with open(os.devnull, "w") as sink, contextlib.redirect_stdout(sink):
            yield
    finally:
        try:
            _flush_c_stdio()
        finally:
            os.dup2(saved, 1)
            os.close(saved)


def _flush_c_stdio() -> None:
    """``fflush(NULL)`` of the C library, where it can be found (no-op otherwise)."""
    try:
        ctypes.CDLL(None).fflush(None)
    except Exception:  # no C library handle on this platform (OSError, AttributeError, TypeError on Windows)
        pass


def solver_stats(solver: ca.Function) -> dict[str, Any]:
    """The statistics of a solver's last call (``solver.stats()``), or a failure record if CasADi cannot give them.

    CasADi 3.8.2's ``sqpmethod`` can raise ``RuntimeError: basic_string:
    construction from null is not valid`` from ``stats()`` after a call whose
    QP step failed (found in ``pwaopt study mpc-nl3``, 2026-12-21); a caller
    then gets ``{"success": False, "return_status": "stats unavailable: ..."}``
    and treats the call as failed (a fallback, a rejected step) instead of
    stopping.

    Parameters
    ----------
    solver : casadi.Function
        A solver built by this module, after at least one call.

    Returns
    -------
    dict
    """
    try:
        return dict(solver.stats())
    except RuntimeError as exc:
        return {"success": False, "return_status": f"stats unavailable: {str(exc).splitlines()[-1].strip()}"}
