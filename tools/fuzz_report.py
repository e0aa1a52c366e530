"""Run the untrusted-shot fuzz cases (tests/fuzzkit.py) outside pytest and print the outcome
table and every distinct finding, e.g. for the README's counts:

    .venv/bin/python tools/fuzz_report.py                      # fast profile (~60 cases)
    .venv/bin/python tools/fuzz_report.py --profile medium     # ~210 cases, subprocesses
    .venv/bin/python tools/fuzz_report.py --profile long       # ~1060, mostly in-process
    ... --groups product,output --mode inprocess --json out.json --notes --list

The cases are the ones ``tests/test_fuzz_shots.py`` runs for the same profile (Hypothesis with
``derandomize=True``). Exit status 1 when a case breaks the contract, 0 otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests"))

import fuzzkit as fk  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--profile", default=None, choices=sorted(fk.PROFILE_CASES),
                   help=f"default: ${fk.PROFILE_ENV} or fast")
    p.add_argument("--groups", default=",".join(fk.GROUPS), help="comma-separated groups (default: all)")
    p.add_argument("--mode", default=None, choices=("subprocess", "inprocess", "mixed"),
                   help="how the commands run (default: from the profile)")
    p.add_argument("--json", default=None, help="write every outcome to this JSON file")
    p.add_argument("--keep", default=None, metavar="DIR", help="keep the case folders under DIR")
    p.add_argument("--notes", action="store_true", help="list garbage-accepted findings too")
    p.add_argument("--list", action="store_true", help="list the cases and exit")
    p.add_argument("-v", "--verbose", action="store_true", help="one line per case")
    args = p.parse_args(argv)
    profile = args.profile or fk.profile_name()
    groups = [g for g in args.groups.split(",") if g]
    bad = [g for g in groups if g not in fk.GROUPS]
    if bad:
        p.error(f"unknown group(s) {', '.join(bad)} (expected {', '.join(fk.GROUPS)})")
    if args.list:
        for g in groups:
            for c in fk.draw(g, profile=profile):
                print(f"{g:8} {c.describe()}  expect={c.expect}")
        return 0
    base = args.keep or tempfile.mkdtemp(prefix="qcfzreport_")
    outcomes: list[fk.Outcome] = []
    t0 = time.monotonic()

    def progress(o: fk.Outcome) -> None:
        if args.verbose:
            secs = sum(r.seconds for r in o.runs)
            print(f"{len(outcomes) + 1:5d} {secs:6.1f}s {o.klass:16} {o.case.describe()[:110]}", flush=True)
        elif len(outcomes) % 10 == 9:
            print(f"... {len(outcomes) + 1} cases, {time.monotonic() - t0:.0f} s", file=sys.stderr, flush=True)

    try:
        for g in groups:
            def record(o, _progress=progress):
                _progress(o)
                outcomes.append(o)

            fk.explore(g, os.path.join(base, g), profile=profile, mode=args.mode, keep=bool(args.keep),
                       progress=record)
    finally:
        if not args.keep:
            import shutil

            shutil.rmtree(base, ignore_errors=True)
    ran = [o for o in outcomes if o.klass != "skipped"]
    print(f"\nqcusd fuzz: profile {profile}, {len(ran)} cases ({len(outcomes) - len(ran)} skipped) in "
          f"{time.monotonic() - t0:.0f} s\n")
    print(fk.summary_table(ran))
    print()
    print(fk.format_failures(ran, limit=200, notes=args.notes))
    if args.json:
        with open(args.json, "w") as f:
            json.dump([o.to_json() for o in outcomes], f, indent=1, default=repr)
    return 1 if any(o.failed for o in ran) else 0


if __name__ == "__main__":
    sys.exit(main())
