"""`flightstack sweep SPEC.toml`: fly a campaign of --direct trial runs, then its table and report."""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from pathlib import Path

from flightstack.cli_args import count


def add_parser(sub) -> None:
    p = sub.add_parser("sweep", help="a campaign: trial runs over settings and seeds, one Parquet table and a report")
    p.add_argument("spec", type=Path, metavar="SPEC.toml", help="the sweep (docs/campaigns.md)")
    p.add_argument("--out", type=Path, help="output folder (default results/sweep-<spec>-<UTC time>/)")
    p.add_argument("--workers", type=count, default=os.cpu_count() or 1, help="tasks in parallel (default: one per core)")
    p.add_argument("--ray", metavar="ADDRESS|auto", help="run the tasks on this Ray cluster (pip install 'flightstack[cluster]')")
    p.add_argument("--resume", action="store_true", help="carry on an interrupted sweep in --out: finished runs are not flown again")
    p.add_argument("--allow-code-change", action="store_true",
                   help="with --resume: carry on although the code changed since the recorded runs (the table's code column tells them apart)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def run(args) -> int:
    from mission.campaign import extra

    if why := extra.missing():  # before anything is compiled, read or written
        print(f"error: {why}", file=sys.stderr)
        return 1
    from mission import precompile
    from mission.campaign import local_pool

    if args.resume and args.out is None:
        print("error: --resume needs the --out folder of the sweep to carry on", file=sys.stderr)
        return 2
    if args.allow_code_change and not args.resume:
        print("error: --allow-code-change goes with --resume", file=sys.stderr)
        return 2
    precompile.ensure(progress=not args.quiet, quiet=True)  # quiet: its runs fly in-process; first: the workers' warm-up and the spec's checks would compile each alone
    # the workers start now, before this process's own imports (local: the fork server's warm-up; Ray:
    # the cluster joined and its actors), and the spec's checks run on one of them
    # (local_pool.problems, Cluster.problems); stopped if nothing flies
    pool = local_pool.start(args.workers) if args.ray is None else None
    from mission.campaign import runner

    cluster = runner.start_ray(args.workers, args.ray) if args.ray is not None else None
    try:
        return _sweep(args, pool, cluster)
    finally:  # after a sweep, its workers are gone already
        if pool is not None:
            local_pool.stop(pool)
        if cluster is not None:
            cluster.stop()


def _import_report() -> None:
    import pyarrow.parquet  # noqa: F401 - the table's (pandas imports it at the first write)
    import scipy.stats  # noqa: F401 - mission.stats imports it at its first statistic

    from mission.campaign import report  # noqa: F401 - Matplotlib, pandas


def _sweep(args, pool, cluster) -> int:
    from mission.campaign import local_pool, runner, spec, version
    from mission.campaign.table import Store

    # the table's and the report's imports (pandas, Matplotlib, scipy.stats: ~1.7 s of CPU) while the
    # workers warm up and fly, not after the last run
    threading.Thread(target=_import_report, name="report-imports", daemon=True).start()
    try:
        sweep = spec.load(args.spec, cluster.problems if cluster is not None else local_pool.problems(pool))
    except spec.SpecError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except runner.RunFailed as e:  # no Ray, no cluster: nothing to check the spec on, nothing flown
        print(f"error: {e}", file=sys.stderr)
        return 1
    out = args.out or Path("results") / f"sweep-{args.spec.stem}-{time.strftime('%Y%m%d-%H%M%S', time.gmtime())}"
    store = Store(out)
    if store.done() and not args.resume:
        print(f"error: {out} holds a sweep's runs already: --resume to carry it on, or another --out", file=sys.stderr)
        return 2
    code = version.current()
    mixed = version.resume_problem(store.code_versions(), code, bool(store.done()))
    if mixed and not args.allow_code_change:
        print(f"error: {out}: the code changed: {mixed}. Resuming would mix results of two versions in one table: "
              f"sweep into another --out, or --resume --allow-code-change to carry on anyway", file=sys.stderr)
        return 2
    if mixed:
        print(f"warning: {out}: {mixed}; carrying on (--allow-code-change): the table's code column tells the runs apart",
              file=sys.stderr)
    store.add_code_version(code)
    (out / "spec.toml").write_text(args.spec.read_text())
    tasks = runner.tasks_of(sweep)

    def on_error(task, e):
        print(f"\nrun failed: seed {task.seed}, {dict(task.settings)}: {type(e).__name__}: {e}", file=sys.stderr)

    signal.signal(signal.SIGTERM, _interrupt)  # a batch system's stop is an interrupt like Ctrl-C
    # Ctrl-C too, even when started with SIGINT ignored (a non-interactive shell's background job):
    # Python then leaves it ignored, and the stop the sweep promises would never come
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        failed = runner.run(tasks, store, args.workers, args.ray, not args.quiet, on_error, pool, cluster)
    except runner.RunFailed as e:  # no Ray, no cluster: a failure at run time, nothing flown
        print(f"error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        n = len(store.done() & {t.key for t in tasks})
        print(f"\ninterrupted: {n} of {len(tasks)} tasks recorded in {out}; carry on with --resume --out {out}", file=sys.stderr)
        return 130
    df = store.merge(tasks)
    from mission.campaign import report  # imported meanwhile (_import_report)

    md = report.write(df, list(sweep.axes), list(sweep.controllers), out)
    print(f"{len(df)} runs -> {out / 'table.parquet'}, {md}")
    if failed:
        print(f"error: {failed} of {len(tasks)} tasks failed (not in the table; --resume retries them)", file=sys.stderr)
        return 1
    return 0
