"""``pwaopt transition``: the N^p transition models (5.39) of a switched linear system file."""

from __future__ import annotations

import argparse

from pwaopt.cli.records import default_beside

__all__ = ["cmd_transition"]


def cmd_transition(args: argparse.Namespace) -> int:
    """Run ``pwaopt transition``; returns the exit code."""
    from pwaopt.exceptions import SizeLimitError
    from pwaopt.output import OutputSet
    from pwaopt.transition import transition_models
    from pwaopt.transition.file_format import (
        equation_text,
        read_switched_system,
        transition_models_json,
    )

    out = args.output or default_beside(args.spec, "-transition.json")
    with OutputSet({"-o/--output": out}, {"SPEC.json": args.spec}) as outputs:
        system = read_switched_system(args.spec, symbolic=args.symbolic)
        try:
            tms = transition_models(system.A, system.B, system.C, symbolic=system.symbolic,
                                    max_sequences=args.max_sequences)
        except SizeLimitError:
            raise
        except ValueError as exc:  # DataError, UnobservableError
            raise type(exc)(f"{args.spec}: {exc}") from None
        first = next(iter(tms.values()))
        p, r, q = first.order, first.n_outputs, first.n_inputs
        print(f"{system.n_modes} modes, state dimension p={p}, {q} input(s), {r} output(s): {len(tms)} transition "
              f"models (5.39), y(t+{p}) from y(t..t+{p - 1}) and u(t..t+{p - 1}); modes numbered from 0"
              + (f"; symbols {', '.join(sorted(system.symbols))}" if system.symbolic else ""))
        for seq, tm in tms.items():
            print(f"  sigma={seq}: {equation_text(tm)}")
        outputs.stage_text("-o/--output", transition_models_json(tms, n_modes=system.n_modes,
                                                                 symbols=list(system.symbols)))
        print("wrote " + ", ".join(str(p) for p in outputs.commit()))
        return 0
