"""``wgpu-cars validate``: compile every shader and build every pipeline on the current adapter.

WGSL: the programs come from the renderer itself, so nothing is listed twice:
each pass class's ``variants()`` (every class in ``wgpu_cars/passes/``), the
compute programs (equirect -> cube, the three IBL precompute kernels at the
settings' default and extreme sample counts) and the mip generator for each
format it runs on. Every distinct shader module (source text after includes
and flags) goes through naga with ``device.create_shader_module``; then a
render or compute pipeline with its explicit layout is built for every
program (or, with ``--pipelines covering``, for a covering set: each module
at least once and every pair of flag / override / pipeline-state values that
occurs). Errors name the original file and line with the offending source line.

GLSL ES 3.00 reference set (``shaders_wgsl/es300/``): each file through
glslangValidator as ES 3.00, to SPIR-V, through naga; then the reference
pipelines (see :mod:`wgpu_cars.qa.es300`).

Exit status: 0 all ok, 1 a shader or pipeline failed, 3 the GLSL ES set could
not be checked because a tool is missing (pass ``--wgsl-only`` to skip it).
"""

from __future__ import annotations

import importlib
import inspect
import itertools
import pkgutil
import time
from dataclasses import asdict, dataclass, field, fields

from .. import output, passes
from ..gpu import shaders, textures
from ..gpu.device import get_gpu
from ..gpu.pipelines import PipelineCache
from ..gpu.present import Presenter
from ..passes import environment, ibl
from ..passes.base import Pass
from ..settings import IBLSettings
from . import es300


@dataclass
class Entry:
    kind: str  # wgsl-module | wgsl-pipeline | es300-file | es300-pipeline
    name: str
    source: str  # where it comes from (pass class, compute program, es300 program)
    status: str  # ok | error | skipped
    error: str = ""
    ms: float = 0.0
    detail: dict = field(default_factory=dict)


# -- what the renderer can build -------------------------------------------------

def pass_programs() -> dict:
    """``{label: [programs]}`` from every Pass subclass in wgpu_cars/passes (classes sharing ``variants()`` once)."""
    by_definer: dict = {}
    for info in sorted(pkgutil.iter_modules(passes.__path__), key=lambda i: i.name):
        mod = importlib.import_module(f"{passes.__name__}.{info.name}")
        for _, cls in inspect.getmembers(mod, inspect.isclass):
            if cls is Pass or not issubclass(cls, Pass) or cls.__module__ != mod.__name__:
                continue
            definer = next(c for c in cls.__mro__ if "variants" in c.__dict__)
            by_definer.setdefault(definer, []).append(cls)
    out = {}
    for definer, classes in by_definer.items():
        public = sorted(c.__name__ for c in classes if not c.__name__.startswith("_")) or [definer.__name__]
        label = f"{definer.__module__.rsplit('.', 1)[-1]}.{'/'.join(public)}"
        out[label] = list(definer.variants()) if definer is not Pass else []
    return out


def compute_programs() -> dict:
    """The module-level programs that are not pass variants: environment, IBL, mip generation, the viewer's blit."""
    meta = {f.name: f for f in fields(IBLSettings)}

    def counts(name):
        f = meta[name]
        return sorted({f.metadata["lo"], f.default, f.metadata["hi"]})

    return {
        "environment.EQUIRECT_PROGRAM": [environment.EQUIRECT_PROGRAM],
        "ibl.irradiance_program": [ibl.irradiance_program(n) for n in counts("irradiance_samples")],
        "ibl.prefilter_program": [ibl.prefilter_program(n) for n in counts("prefilter_samples")],
        "ibl.lut_program": [ibl.lut_program(n) for n in counts("lut_samples")],
        "textures.mip_program": [textures.mip_program(f) for f in textures.MIP_FORMATS],
        "present.Presenter": Presenter.variants(),
    }


def module_key(prog) -> tuple:
    return (prog.shader, prog.flags, tuple(g.key if g else None for g in prog.groups))


def _features(prog) -> dict:
    """What varies between the programs of one shader: flags, overrides, pipeline state."""
    f = {f"#{k}": v for k, v in prog.flags}
    f.update({k: v for k, v in prog.constants})
    for name in ("vs_entry", "fs_entry", "entry", "targets", "depth_format", "depth_compare", "depth_write", "cull_mode", "front_face",
                 "vertex_buffers"):
        if hasattr(prog, name):
            f[f"@{name}"] = getattr(prog, name)
    return f


def covering_set(programs: list) -> list:
    """A subset with every module at least once and every occurring pair of feature values (greedy)."""
    chosen, seen_modules = [], set()
    by_shader: dict = {}
    for p in programs:
        by_shader.setdefault(p.shader, []).append(p)
    for progs in by_shader.values():
        pairs = {p: {tuple(sorted(x)) for x in itertools.combinations(sorted(_features(p).items(), key=repr), 2)} or {("single",)}
                 for p in progs}
        uncovered = set().union(*pairs.values())
        todo = list(progs)
        while todo and (uncovered or any(module_key(p) not in seen_modules for p in todo)):
            best = max(todo, key=lambda p: (module_key(p) not in seen_modules, len(pairs[p] & uncovered)))
            if module_key(best) in seen_modules and not (pairs[best] & uncovered):
                break
            todo.remove(best)
            chosen.append(best)
            seen_modules.add(module_key(best))
            uncovered -= pairs[best]
    return chosen


def describe(prog) -> str:
    flags = [k for k, v in prog.flags if v]
    consts = [f"{k}={int(v) if isinstance(v, bool) else v}" for k, v in prog.constants]
    entry = getattr(prog, "fs_entry", None) or getattr(prog, "entry", None)
    parts = [prog.shader]
    if flags:
        parts.append("[" + " ".join(flags) + "]")
    if consts:
        parts.append(" ".join(consts))
    if entry and entry not in ("fs_main", "cs_main"):
        parts.append(f"entry={entry}")
    targets = getattr(prog, "targets", ())
    if targets:
        parts.append("-> " + ",".join(t for t, _ in targets))
    return " ".join(parts)


# -- checks ---------------------------------------------------------------------------

def _timed(fn):
    t = time.perf_counter()
    try:
        fn()
        return "ok", "", (time.perf_counter() - t) * 1e3
    except Exception as exc:  # every failure is reported, none stops the run
        return "error", str(exc), (time.perf_counter() - t) * 1e3


def check_wgsl(device, groups: dict, mode: str = "all") -> tuple:
    """Entries for every distinct module and every (or the covering set of) pipeline; and the program count."""
    cache = PipelineCache()  # a fresh cache: everything is really created here
    programs, origin = [], {}
    for label, progs in groups.items():
        for p in progs:
            if p not in origin:
                origin[p] = label
                programs.append(p)
    entries, by_text, text_of, load_error = [], {}, {}, {}
    for p in programs:
        try:
            text_of[p] = p.source().text
        except shaders.ShaderError as exc:  # a missing include or unknown flag: reported per module below
            text_of[p] = f"<load error> {exc}"
            load_error[text_of[p]] = str(exc)
        by_text.setdefault(text_of[p], []).append(p)
    failed, mod_entry = set(), {}
    for text, progs in by_text.items():
        p = progs[0]
        if text in load_error:
            status, err, ms = "error", load_error[text], 0.0
        else:
            status, err, ms = _timed(lambda p=p: shaders.compile_module(device, p.source()))
        flags = [k for k, v in p.flags if v]
        name = p.shader + (" [" + " ".join(flags) + "]" if flags else "")
        labels = sorted({origin[q] for q in progs})
        mod_entry[text] = Entry("wgsl-module", name, ", ".join(labels), status, err, ms,
                                {"programs": len(progs), "pipelines_ok": 0, "pipelines_failed": 0})
        entries.append(mod_entry[text])
        if status != "ok":
            failed.add(text)
    build = programs if mode == "all" else covering_set(programs)
    for p in build:
        if text_of[p] in failed:
            entries.append(Entry("wgsl-pipeline", describe(p), origin[p], "skipped", "its shader module failed to compile"))
            continue

        def make(p=p):
            try:
                p.pipeline(device, cache)
            except shaders.ShaderError as exc:
                # map any naga span in the pipeline error back to the file and line
                raise shaders.ShaderError(shaders.format_naga_error(p.source(), str(exc))) from None

        status, err, ms = _timed(make)
        entries.append(Entry("wgsl-pipeline", describe(p), origin[p], status, err, ms))
        mod_entry[text_of[p]].detail["pipelines_ok" if status == "ok" else "pipelines_failed"] += 1
    return entries, len(programs)


def check_es300(device) -> list:
    entries = []
    missing = {k: v for k, v in es300.tools().items() if k.endswith(".missing")}
    files = es300.es_files()
    if missing:
        reason = "; ".join(missing.values())
        return [Entry("es300-file", f, "es300", "skipped", reason) for f in files]
    bad_files = set()
    for f in files:
        status, err, ms = _timed(lambda f=f: es300.naga_module(device, es300.compile_es(f)))
        entries.append(Entry("es300-file", f, "es300", status, err, ms))
        if status != "ok":
            bad_files.add(f)
    for prog in es300.programs():
        name = f"{prog.name}: {prog.vert} + {prog.frag or '(no fragment stage)'}"
        if {prog.vert, prog.frag} & bad_files:
            entries.append(Entry("es300-pipeline", name, "es300", "skipped", "a shader file of it failed"))
            continue
        status, err, ms = _timed(lambda prog=prog: prog.pipeline(device))
        entries.append(Entry("es300-pipeline", name, "es300", status, err, ms))
    return entries


# -- report ------------------------------------------------------------------------------

def _print_entry(e: Entry, verbose: bool) -> None:
    tag = {"ok": "ok   ", "error": "ERROR", "skipped": "skip "}[e.status]
    d = e.detail
    extra = ""
    if "programs" in d:
        extra = (f"  ({d['programs']} programs, {d['pipelines_ok']} pipelines ok"
                 + (f", {d['pipelines_failed']} failed)" if d["pipelines_failed"] else ")"))
    if e.status == "ok" and e.kind == "wgsl-pipeline" and not verbose:
        return
    print(f"{tag} {e.kind:15s} {e.name}{extra}  <- {e.source}  {e.ms:.0f} ms")
    if e.error:
        for line in e.error.splitlines():
            print(f"        {line}")


def run(args) -> int:
    t0 = time.perf_counter()
    out_path = output.check_outputs([("--json", args.json, output.JSON)]).get("--json")
    gpu = get_gpu()
    device = gpu.device
    print(f"adapter: {gpu.info.get('device', '?')} ({gpu.info.get('backend_type', '?')})")
    groups = pass_programs()
    empty = [k for k, v in groups.items() if not v]
    groups.update(compute_programs())
    t_wgsl = time.perf_counter()
    wgsl, n_programs = check_wgsl(device, groups, args.pipelines)
    t_wgsl = time.perf_counter() - t_wgsl
    t_es = time.perf_counter()
    es = [] if args.wgsl_only else check_es300(device)
    t_es = time.perf_counter() - t_es
    entries = wgsl + es
    for e in entries:
        _print_entry(e, args.verbose)
    by = lambda kind, status=None: [e for e in entries if e.kind == kind and (status is None or e.status == status)]  # noqa: E731
    mods, pipes = by("wgsl-module"), by("wgsl-pipeline")
    summary = {
        "wgsl_modules": len(mods), "wgsl_modules_failed": len(by("wgsl-module", "error")),
        "wgsl_programs": n_programs, "wgsl_pipelines_built": len(pipes) - len(by("wgsl-pipeline", "skipped")),
        "wgsl_pipelines_failed": len(by("wgsl-pipeline", "error")), "pipeline_mode": args.pipelines,
        "es300_files": len(by("es300-file")), "es300_files_failed": len(by("es300-file", "error")),
        "es300_pipelines": len(by("es300-pipeline")), "es300_pipelines_failed": len(by("es300-pipeline", "error")),
        "skipped": len([e for e in entries if e.status == "skipped"]),
        "passes_without_variants": empty,
        "seconds": {"wgsl": round(t_wgsl, 2), "es300": round(t_es, 2), "total": round(time.perf_counter() - t0, 2)},
    }
    cover = ("" if args.pipelines == "all"
             else f" (covering set of {n_programs} programs: every module, every pair of flag/override/state values)")
    print(f"\nWGSL: {summary['wgsl_modules']} modules ({summary['wgsl_modules_failed']} failed), "
          f"{summary['wgsl_pipelines_built']} pipelines built{cover} ({summary['wgsl_pipelines_failed']} failed), {t_wgsl:.1f} s")
    if args.wgsl_only:
        print("GLSL ES 3.00: not checked (--wgsl-only)")
    else:
        print(f"GLSL ES 3.00: {summary['es300_files']} files ({summary['es300_files_failed']} failed), "
              f"{summary['es300_pipelines']} pipelines ({summary['es300_pipelines_failed']} failed), {t_es:.1f} s")
    for label in empty:
        print(f"warning: {label} lists no variants(); its shaders are not validated")
    if out_path is not None:
        print(f"wrote {output.write_json(out_path, {'adapter': gpu.info, 'summary': summary, 'entries': [asdict(e) for e in entries]})}")
    failed = (summary["wgsl_modules_failed"] + summary["wgsl_pipelines_failed"]
              + summary["es300_files_failed"] + summary["es300_pipelines_failed"])
    if failed:
        print(f"FAILED: {failed} shader(s) or pipeline(s)")
        return 1
    if any(e.status == "skipped" and e.kind.startswith("es300") for e in entries):
        print("INCOMPLETE: the GLSL ES set was skipped (a tool is missing; see above), use --wgsl-only to skip it on purpose")
        return 3
    print(f"all ok in {time.perf_counter() - t0:.1f} s")
    return 0


def add_arguments(p) -> None:
    p.add_argument("--json", metavar="OUT", help="also write every result as JSON")
    p.add_argument("--pipelines", choices=("all", "covering"), default="all",
                   help="all: a pipeline for every program (default); covering: every module once plus every pair of variant values")
    p.add_argument("--wgsl-only", action="store_true", help="skip the GLSL ES 3.00 reference set")
    p.add_argument("-v", "--verbose", action="store_true", help="print a line for every pipeline, not only for failures")
    p.set_defaults(func=run)
