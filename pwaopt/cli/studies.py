"""``pwaopt study``, ``pwaopt report`` and ``pwaopt demo``: the studies of :mod:`pwaopt.studies` and their report."""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time

__all__ = ["cmd_demo", "cmd_report", "cmd_study"]


def cmd_study(args: argparse.Namespace) -> int:
    """Run ``pwaopt study``; returns the exit code (1 when some of several studies failed)."""
    from pwaopt import studies
    from pwaopt.studies.report import markdown_table

    if args.list:
        for name in studies.names():
            print(f"{name:28s} {studies.get(name).title}")
        return 0
    if not args.name:
        raise ValueError("give a study name, or --list to see them")
    if args.scheduler and args.backend != "dask":
        raise ValueError("--scheduler needs --backend dask")
    if args.data is not None and not args.data.is_dir():  # an explicit --data that is not there says so now
        what = "is not a folder" if args.data.exists() else "does not exist"
        raise ValueError(f"--data {args.data} {what}: give the folder holding cascaded_tanks.csv")
    if args.backend == "dask" and importlib.util.find_spec("distributed") is None:
        raise ValueError("the dask backend needs dask[distributed]: pip install 'pwaopt[dask]' (or 'dask[distributed]')")
    names = list(args.name)
    if names == ["all"]:
        names = studies.names()
    elif "all" in names:
        raise ValueError("'all' runs every study: give it alone")
    try:
        if len(names) == 1 and args.name != ["all"]:
            doc = studies.run_study(names[0], args.out, quick=args.quick, seed=args.seed, jobs=args.jobs,
                                    data_dir=args.data, backend=args.backend, scheduler=args.scheduler)
            print(f"{doc['study']}: {doc['title']}  ({doc['seconds']:.1f} s)")
            print(markdown_table(doc["table"]))
            if doc["reference"]:
                print("thesis:")
                print(markdown_table(doc["reference"]))
            for note in doc["notes"]:
                print(f"note: {note}")
            for verdict in doc.get("verdicts", []):
                print(f"verdict: {verdict['sentence']}")
            print(f"wrote {args.out / (names[0] + '.json')}, {args.out / (names[0] + '.md')}"
                  + "".join(f", {args.out / f}" for f in doc["figures"]))
            return 0
        start = time.perf_counter()
        docs = studies.run_studies(names, args.out, quick=args.quick, seed=args.seed, jobs=args.jobs,
                                   data_dir=args.data, backend=args.backend, scheduler=args.scheduler)
        wall = time.perf_counter() - start
    finally:
        if args.backend == "dask":
            studies.close_dask()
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


def cmd_report(args: argparse.Namespace) -> int:
    """Run ``pwaopt report``; returns the exit code."""
    from pwaopt.studies.report import load_documents, write_report

    docs = load_documents(args.folder)
    if not docs:
        raise ValueError(f"{args.folder} holds no study results (NAME.json written by 'pwaopt study')")
    md, html = write_report(args.folder, docs)
    print(f"{len(docs)} studies; wrote {md}, {html}")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """Run ``pwaopt demo``; returns the exit code."""
    from pwaopt.studies import run_demo

    print(run_demo(args.out, seed=args.seed))
    return 0
