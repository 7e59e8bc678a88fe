"""`flightstack trial NAME`: rerun one of the paper's experiments (or all), both controllers."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from flightstack.cli_args import count
from mission import protocols

ALL = "all"


def add_parser(sub) -> None:
    p = sub.add_parser("trial", help="rerun a paper experiment in the SITL and report its metrics and figures")
    p.add_argument("name", choices=[*protocols.PROTOCOLS, ALL], metavar="NAME", help=f"{', '.join(protocols.PROTOCOLS)} or {ALL}")
    p.add_argument("--runs", type=count, help="disturbance runs per controller (>= 1; default 10, as the paper)")
    p.add_argument("--modes", default="thrust,classic", help="controllers, comma-separated: classic, thrust, fc, fc-thrust, rpm, power, indi "
                        "(mission/modes.py); default thrust,classic")
    p.add_argument("--seed", type=int, default=1, help="world seed, the same for both controllers (default 1)")
    p.add_argument("--out", type=Path, help="output folder (default results/<NAME>-<UTC time>/; with all, one sub-folder per trial)")
    p.add_argument("--workers", type=count, default=os.cpu_count() or 1,
                   help="local worker processes, one job per trial and controller (default: one per core)")
    p.add_argument("--direct", action="store_true", help="in-process lockstep, no sockets (batch work)")
    p.add_argument("--mocap", choices=("internal", "natnet"), default="internal",
                   help="natnet: position through the SITL's NatNet server and a mocap-bridge (docs/mocap.md)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="set",
                   help="for these runs: a world constant by its parameter-file key (e.g. fan.jet.test_speed=6, "
                        "rotor.radius=0.05) or a flight-stack parameter (e.g. ATT_P_P=0.4); repeatable")
    p.add_argument("--ulog", action="store_true",
                   help="over MAVLink, each vehicle also writes its .ulg of every loop signal beside its .tlog "
                        "(logs-<mode>/; off by default: it was ~45 %% of a vehicle's CPU)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from mission import report
    from mission.gcs import GcsError
    from mission import precompile
    from mission.settings import SettingsError, parse
    from mission.trial import import_report, run_trials

    from mission.modes import parse as parse_modes

    try:
        modes = parse_modes(args.modes)
    except ValueError as e:
        print(f"flightstack trial: --modes: {e}", file=sys.stderr)
        return 2
    names = list(protocols.PROTOCOLS) if args.name == ALL else [args.name]
    try:
        settings = parse(args.set)
    except SettingsError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    root = args.out or Path("results") / f"{args.name}-{stamp}"

    def folder(name: str) -> Path:
        return root / name if args.name == ALL else root

    # first: checking --set builds the world, which would compile its half alone, in this process;
    # the report's imports meanwhile, on the core the last stage leaves free
    precompile.ensure(progress=not args.quiet, quiet=args.direct, meanwhile=import_report)
    try:
        results = run_trials(names, modes, args.runs, args.seed, folder, args.workers, args.direct, not args.quiet, settings,
                             args.mocap, args.ulog)
    except SettingsError as e:  # refused before any folder is made or anything flies
        print(f"error: {e}", file=sys.stderr)
        return 2
    except GcsError as e:
        print(f"flightstack trial: {e}", file=sys.stderr)
        return 1
    for name, a in results.items():
        print(report.table(a.summary))
        print(f"-> {folder(name)}/summary.json, timeseries.csv, *.png\n")
    return 0
