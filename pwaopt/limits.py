"""The stated limits of pwaopt, in one place (no imports: the command line reads them cheaply).

Each limit is checked before the work it guards starts, and the error names
the limit and the argument (or command-line option) that raises it; see
:func:`pwaopt._validation.check_limit`.

============================  ==========================================  ===============================
limit                         guards                                      raise it with
============================  ==========================================  ===============================
:data:`MAX_STEPS`             length of one closed-loop run               ``closed_loop(max_steps=)``,
                                                                          ``pwaopt control --max-steps``
:data:`MAX_SEQUENCES`         N**p transition models derived in one call  ``transition_models(max_sequences=)``,
                                                                          ``pwaopt transition --max-sequences``
:data:`MAX_MEMORY`            memory estimate of an LGM/LHM fit (bytes)   ``lgm(max_memory=)``,
                                                                          ``pwaopt identify --max-memory``;
                              and of the predictive enumeration's dense   ``PredictiveControl(max_memory=)``,
                              QPs (bytes)                                 ``pwaopt control --max-memory``
:data:`MAX_HORIZON`           prediction horizon of predictive control    ``PredictiveControl(max_horizon=)``,
                                                                          ``OracleNMPC(max_horizon=)``,
                                                                          ``pwaopt control --max-horizon``
:data:`MAX_ABS_VALUE`         magnitude of a number in a data file        (fixed: rescale the data)
:data:`DIVERGENCE_FACTOR`     the divergence rule's bound, as a multiple  ``closed_loop(divergence_bound=)``
                              of the data's largest magnitude
============================  ==========================================  ===============================

One limit lives beside the code it guards: the work of one IPOPT iteration
of ``pwaopt.pwarx.refine`` (``MAX_REFINE_WORK`` in
:mod:`pwaopt.pwarx.refine_problem`; ``refine(max_work=)``,
``pwaopt refine --max-work``).
"""

__all__ = ["BYTES_PER_STEP", "DIVERGENCE_FACTOR", "MAX_ABS_VALUE", "MAX_HORIZON", "MAX_MEMORY", "MAX_SEQUENCES",
           "MAX_STEPS"]

#: Longest prediction horizon of predictive control accepted by default.  The problem grows with H
#: (the shooting NLP's variables and constraints, the MILP's binaries: N H, the enumeration's mode
#: sequences); measured on a 4-mode nl2 model: H = 1000 built in 4.5 s (IPOPT) and 8.7 s (HiGHS MILP,
#: whose first step took over 50 s), H = 10^6 did not build in 3 minutes.  The studies use H <= 10.
MAX_HORIZON = 1000
#: Longest closed-loop run (samples) accepted by default.
MAX_STEPS = 10**6
#: Approximate memory of one closed-loop sample, per input (bytes): the loop's
#: buffers and the result's arrays (y, u, mode, plant mode, feasibility,
#: timing, reference).
BYTES_PER_STEP = 120
#: Most switching sequences (transition models) derived in one call by
#: default; each takes about 1-5 ms for p = 4..8, so this is minutes of work
#: there, but a model's time grows with p (about 7 ms at p = 12, 26 ms at
#: p = 16, 90 ms at p = 24; measured 2026-12-22): 2**16 sequences pass the
#: limit and take about half an hour.
MAX_SEQUENCES = 10**5
#: Default limit (bytes) of the memory estimate of an LGM/LHM fit.
MAX_MEMORY = 4e9
#: Largest magnitude accepted in a data cell.  The fits square and multiply
#: the data (squared errors, Gram matrices summed over the record); 1e100
#: squared is 1e200, which leaves a margin of 1e108 below the largest double
#: (1.8e308) for sums over long records and for weights.
MAX_ABS_VALUE = 1e100
#: A run is declared diverged when ``|y|`` exceeds this many times the
#: largest magnitude of the data it is compared with.
DIVERGENCE_FACTOR = 1e3
