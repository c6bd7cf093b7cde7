"""Run the fuzz cases outside pytest: ``python tests/fuzz/run.py [--seed S] [--cases N] [--case K] [--json OUT]``.

``--case K`` rebuilds and runs one case of a seed (what a failure report prints); ``--keep DIR`` keeps the
case folders (the inputs each case was given) for a look.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import fuzzcases


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--cases", type=int, default=200)
    p.add_argument("--case", type=int, default=None, help="run only this case index")
    p.add_argument("--keep", metavar="DIR", help="write the case folders here and keep them")
    p.add_argument("--json", metavar="OUT", help="also write the report as JSON")
    p.add_argument("-v", "--verbose", action="store_true", help="one line per case: kind, outcome, seconds, what, the error message")
    p.add_argument("--timeout", type=float, default=60.0, help="seconds per case before it counts as a hang")
    p.add_argument("--kind", action="append", choices=sorted(fuzzcases.KINDS), help="only cases of this kind (repeatable)")
    p.add_argument("--table", action="store_true", help="also print the hostile kind's table: cases, clear, tracebacks, hangs, "
                                                        "silently wrong per class (issue 22)")
    args = p.parse_args(argv)
    if args.case is not None:
        c = fuzzcases.make_case(args.seed, args.case, args.kind)
        print(f"case {args.case} ({c.kind}): {c.summary}")
        images = (".png", ".jpg", ".hdr", ".bmp", ".tga", ".gif", ".tif", ".webp")
        for name, data in sorted(c.files.items()):
            text = len(data) < 1500 and b"\0" not in data[:200] and not name.endswith(images)
            shown = "\n    " + data.decode("utf-8", "replace").replace("\n", "\n    ") if text else ""
            print(f"  {name}: {len(data)} bytes{shown}")
    rep = fuzzcases.run(args.seed, args.cases, args.case, root=Path(args.keep) if args.keep else None, log=print, timeout=args.timeout,
                         verbose=print if args.verbose else None, kinds=args.kind)
    print(fuzzcases.report_text(rep))
    if args.table:
        table = fuzzcases.hostile_table(rep)
        print(f"{'class':<26}{'cases':>6}{'clear':>7}{'tracebacks':>12}{'hangs':>7}{'silently wrong':>16}")
        for cls, row in table.items():
            print(f"{cls:<26}{row['cases']:>6}{row['clear']:>7}{row['tracebacks']:>12}{row['hangs']:>7}{row['silently_wrong']:>16}")
        total = {k: sum(r[k] for r in table.values()) for k in ("cases", "clear", "tracebacks", "hangs", "silently_wrong")}
        print(f"{'all':<26}{total['cases']:>6}{total['clear']:>7}{total['tracebacks']:>12}{total['hangs']:>7}{total['silently_wrong']:>16}")
        rep["hostile_table"] = table
    if args.json:
        Path(args.json).write_text(json.dumps(rep, indent=2))
    return 1 if rep["failures"] else 0


if __name__ == "__main__":
    sys.exit(main())
