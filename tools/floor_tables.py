"""docs/performance.md's floor tables from one `wgpu-cars bench --floor --json` report.

    python tools/floor_tables.py docs/bench/floor.json

prints, per measured configuration, each pass's measured GPU time next to its modelled floor (what the pass does,
priced at this device's unit costs) and the parts of that floor, as Markdown; then the unit costs the floors are made
of. The figures in docs/performance.md are the report's numbers and nothing else.
"""

from __future__ import annotations

import argparse
import json


def pass_table(name: str, c: dict) -> str:
    given = ", ".join(f"{k}={v}" for k, v in c["settings"].items()) or "no settings given"
    rows = [f"**{name}** ({given}): frame {c['frame_wall_ms']:.1f} ms wall clock, passes "
            f"{c['sum_measured_ms']:.1f} ms measured against a floor of {c['sum_floor_ms']:.1f} ms", "",
            "| pass | measured (ms) | floor (ms) | measured / floor | the floor is made of (ms) |", "|---|---|---|---|---|"]
    passes = sorted(c["passes"].items(), key=lambda kv: -kv[1]["measured_ms"])
    for p, v in passes:
        parts = ", ".join(f"{k} {ms:.1f}" for k, ms in sorted(v["parts_ms"].items(), key=lambda kv: -kv[1]) if ms >= 0.05)
        rows.append(f"| `{p}` | {v['measured_ms']:.1f} | {v['floor_ms']:.1f} | {v['ratio']:.2f} | {parts} |")
    pk = c.get("packing")
    if pk:
        rows += ["", f"G-buffer packing into one rgba32uint (measured, not applied): {pk['write_saved_ms']:+.1f} ms saved in "
                     f"the G-buffer's writes, {pk['read_saved_ms']:+.1f} ms in the lighting pass's reads "
                     f"({pk['gbuffer_fragments']:,} and {pk['lighting_fragments']:,} fragments)"]
    return "\n".join(rows)


def unit_table(units: dict) -> str:
    """The unit costs (ms per pixel, triangle or invocation in the report; here ns, and ms per 1280x720 pass)."""
    px = 1280 * 720
    rows = ["| unit | cost | per 1280x720 pass |", "|---|---|---|"]
    fixed = {"pass_fixed": "a pass (fixed)", "dispatch_fixed": "a compute dispatch (fixed)"}
    per_item = {"triangle": "a triangle (depth-only program)", "triangle_gbuffer": "a triangle (the G-buffer's program)"}
    for k, v in units.items():
        if k in ("size", "raw", "rounds", "seconds", "packing"):
            continue
        if k in fixed:
            rows.append(f"| {fixed[k]} | {v:.3f} ms | |")
        elif k in per_item:
            rows.append(f"| {per_item[k]} | {v * 1e6:.0f} ns | |")
        elif isinstance(v, dict):
            rows += [f"| {k.replace('_', ' ')} {f} | {ms * 1e6:.2f} ns | {ms * px:.2f} ms |" for f, ms in v.items()]
        else:
            rows.append(f"| {k.replace('_', ' ')} | {v * 1e6:.2f} ns | {v * px:.2f} ms |")
    return "\n".join(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("report")
    with open(ap.parse_args().report) as f:
        d = json.load(f)
    print(f"{d['size'][0]}x{d['size'][1]}, {d['frames']} frames; unit costs from {d['units']['rounds']} interleaved rounds\n")
    for name, c in d["configs"].items():
        print(pass_table(name, c) + "\n")
    print(unit_table(d["units"]))


if __name__ == "__main__":
    main()
