"""docs/performance.md's figure tables from one `wgpu-cars bench --sweep --json` report.

    python tools/bench_tables.py docs/bench/bench.json

prints the per-pass table (defaults and the three presets), the knob table (the rows docs/performance.md quotes),
the presets against their targets and the savings, as Markdown, so the figures in docs/performance.md are the report's
numbers and nothing else.
"""

from __future__ import annotations

import argparse
import json

PASS_ORDER = ("shadow_dir", "shadow_local", "gbuffer", "light_tiles", "ssao", "ssao_blur", "lighting", "skybox",
              "transparent", "bloom", "tonemap", "post_filter", "resolve", "fxaa")

# (knob, value, label) as docs/performance.md's knob table lists them
KNOB_ROWS = [
    ("ssao", "off", "SSAO", "off"),
    ("ssao", "4/half/box", "SSAO", "4 samples, half, box"),
    ("ssao", "8/half/box", "SSAO", "8, half, box"),
    ("ssao", "16/half/bilateral", "SSAO", "16, half, bilateral (default)"),
    ("ssao", "64/half/bilateral", "SSAO", "64, half, bilateral"),
    ("ssao", "64/full/box", "SSAO", "64, full, box (the original)"),
    ("ssao", "64/full/bilateral", "SSAO", "64, full, bilateral (reference)"),
    ("shadows", "off", "shadows", "off"),
    ("shadows", "1024/hard/c1", "shadows", "1024², hard"),
    ("shadows", "2048/hard/c1", "shadows", "2048², hard"),
    ("shadows", "2048/pcf/c1", "shadows", "2048², PCF"),
    ("shadows", "2048/poisson/c1", "shadows", "2048², Poisson (default)"),
    ("shadows", "2048/pcf/c4", "shadows", "2048², PCF, 4 cascades"),
    ("shadows", "4096/pcf/c1", "shadows", "4096², PCF (reference)"),
    ("ibl", "off", "IBL", "off (constant ambient)"),
    ("ibl.prefilter_samples", "32", "IBL", "prefilter 32 samples"),
    ("ibl.prefilter_samples", "256", "IBL", "prefilter 256 samples (default)"),
    ("ibl.prefilter_samples", "1024", "IBL", "prefilter 1024 samples"),
    ("ibl.prefilter_size", "32", "IBL", "prefilter 32²"),
    ("ibl.prefilter_size", "256", "IBL", "prefilter 256²"),
    ("ibl.lut_samples", "64", "IBL", "LUT 64 samples"),
    ("bloom", "off", "bloom", "off"),
    ("bloom", "mips/4", "bloom", "mips, 4 levels"),
    ("bloom", "mips/6", "bloom", "mips, 6 levels (default)"),
    ("bloom", "gaussian/10/half", "bloom", "Gaussian, 10 passes, half"),
    ("bloom", "gaussian/10", "bloom", "Gaussian, 10 passes, full (the original)"),
    ("render_scale/aa", "0.5/none", "render scale", "0.5"),
    ("render_scale/aa", "0.75/none", "render scale", "0.75"),
    ("render_scale/aa", "1.0/none", "render scale", "1 (default)"),
    ("render_scale/aa", "1.0/fxaa", "render scale", "1 + FXAA"),
    ("render_scale/aa", "1.5/none", "render scale", "1.5"),
    ("render_scale/aa", "2.0/none", "render scale", "2"),
]
PASS_ERROR = {"ao": "AO", "shadow": "visibility", "ambient": "ambient HDR"}
# the rows that are the defaults: a report without the row has the defaults' row in its place
DEFAULT_SETTINGS = {("ssao", "16/half/bilateral"), ("shadows", "2048/poisson/c1"), ("bloom", "mips/6"), ("ibl.prefilter_samples", "256"),
                    ("render_scale/aa", "1.0/none")}


def fmt(x, nd=1):
    return "not run" if x is None else f"{x:.{nd}f}"


def per_pass(rows: dict) -> list[str]:
    cols = [("defaults", rows.get("defaults")), ("`high`", rows.get("preset high")), ("`medium`", rows.get("preset medium")),
            ("`low`", rows.get("preset low"))]
    cols = [(h, r) for h, r in cols if r is not None]
    present = [p for p in PASS_ORDER if any(p in r["pass_ms"] for _, r in cols)]
    out = ["| pass | " + " | ".join(f"{h} (ms)" if i == 0 else h for i, (h, _) in enumerate(cols)) + " |",
           "|---|" + "---|" * len(cols)]
    for p in present:
        out.append(f"| `{p}` | " + " | ".join(fmt(r["pass_ms"].get(p)) for _, r in cols) + " |")
    out.append("| sum of passes (GPU timestamps) | " + " | ".join(fmt(r["gpu_ms"]) for _, r in cols) + " |")
    out.append("| **frame (wall clock)** | " + " | ".join(f"**{r['frame_ms']:.1f}**" for _, r in cols) + " |")
    return out


def knob_table(rows: list[dict]) -> list[str]:
    by = {(r["knob"], str(r["value"])): r for r in rows}
    defaults = next(r for r in rows if r["knob"] == "defaults")
    out = ["| knob | setting | its passes (GPU ms) | FLIP | pass error (RMSE) |", "|---|---|---|---|---|"]
    for knob, value, label, setting in KNOB_ROWS:
        r = by.get((knob, value)) or (defaults if (knob, value) in DEFAULT_SETTINGS else None)
        if r is None:
            continue
        pm = r["pass_ms"]
        if knob == "ssao":
            cost = fmt(pm.get("ssao", 0.0) + pm.get("ssao_blur", 0.0))
        elif knob == "shadows":
            off = by.get(("shadows", "off"))
            cost = "+0.0 in `lighting`" if value == "off" else (
                f"{pm['lighting'] - off['pass_ms']['lighting']:+.1f} in `lighting`" if off else fmt(pm.get("lighting")))
        elif knob == "ibl":
            cost = f"{defaults['pass_ms']['lighting'] - pm['lighting']:.1f} less in `lighting` than the defaults"
        elif knob.startswith("ibl."):
            cost = "as the defaults (precompute only)"
        elif knob == "bloom":
            cost = fmt(pm.get("bloom", 0.0))
        else:
            cost = f"frame {r['frame_ms']:.0f}"
        err = "; ".join(f"{v:.3f} ({PASS_ERROR.get(k, k)})" for k, v in r.get("pass_error", {}).items()) or "-"
        out.append(f"| {label} | {setting} | {cost} | {r['flip']:.4f} | {err} |")
    return out


def presets(report: dict, rows: dict) -> list[str]:
    chosen = report.get("chosen_presets") or {}
    out = ["| preset | frame ms | FLIP | bench's target | met | chosen from this run's front |", "|---|---|---|---|---|---|"]
    for tier in ("low", "medium", "high", "ultra"):
        r = rows.get(f"preset {tier}")
        if r is None:
            continue
        c = chosen.get(tier)
        if c:
            t_ms, t_flip = c["targets"]
            met = f"time {'yes' if r['frame_ms'] <= t_ms else 'no'}, FLIP {'yes' if r['flip'] <= t_flip else 'no'}"
            target = f"<= {t_ms:g} ms, <= {t_flip:g}"
            pick = c["name"] + (" (this preset)" if c["name"] == f"preset {tier}" else "")
        else:
            target, met, pick = "-", "-", "-"
        out.append(f"| `{tier}` | {r['frame_ms']:.1f} | {r['flip']:.4f} | {target} | {met} | {pick} |")
    return out


def savings(report: dict) -> list[str]:
    s = report["savings"]
    out = ["| check | measured | target |", "|---|---|---|"]
    f = s.get("features_off_over_full")
    if f:
        out.append(f"| shadows, SSAO, bloom and IBL off, against the full scene | {f['lean_ms']:.1f} / {f['full_ms']:.1f} ms = "
                   f"**{f['ratio']:.2f}** | <= {f['target']:.2f}: {'met' if f['ratio'] <= f['target'] else 'not met'} |")
    c = s.get("cones_10000_vs_visible_1000")
    if c:
        out.append(f"| 10,000 cones, {c['culled']:,} of them out of view, against only the visible {c['drawn']:,} | "
                   f"{c['all_ms']:.1f} / {c['visible_only_ms']:.1f} ms = **{c['ratio']:.2f}** | <= {c['target']:g}: "
                   f"{'met' if c['ratio'] <= c['target'] else 'not met'} |")
    st = s.get("static_second_frame")
    if st:
        out.append(f"| a static second frame with a shadowed sun | shadow pass {st['first'].get('ms', 0):.1f} ms on the first frame, "
                   f"{'skipped' if not st['second']['ran'] else 'run'} on the second (\"{st['second'].get('reason', '')}\") | skipped: "
                   f"{'met' if st['skipped'] else 'not met'} |")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("report", help="the JSON of wgpu-cars bench --sweep --json")
    a = ap.parse_args()
    with open(a.report) as f:
        report = json.load(f)
    rows = {r["name"]: r for r in report["results"]}
    size = report["size"]
    print(f"<!-- from {a.report}: {size[0]}x{size[1]}, median of {report['frames']} frames -->\n")
    for title, lines in (("Per pass", per_pass(rows)), ("Knobs", knob_table(report["results"])),
                         ("Presets", presets(report, rows)), ("Savings", savings(report))):
        print(f"### {title}\n")
        print("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
