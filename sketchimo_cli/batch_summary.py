"""What a batch says when it is done: the table on stderr, the JSON summary on stdout and
the HTML index linking each job's page."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .jsonout import strict_json
from .spec.manifest import PATH_KEYS, page_name

if TYPE_CHECKING:
    from .batch import BatchResult

SUMMARY_VERSION = 1


def _fmt(value: float | None, digits: int) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def summary_table(result: BatchResult) -> str:
    """Aligned text: one row per job, then the failed jobs' messages and a count line."""
    header = ("job", "clip", "spec", "status", "gated px", "seconds")
    rows = [header]
    for job, r in zip(result.manifest.jobs, result.jobs):
        rows.append((str(job.index), job.name("clip") or "", job.name("spec") or "",
                     r.status, _fmt(r.residual_px, 3), _fmt(r.seconds, 2)))
    widths = [max(len(row[c]) for row in rows) for c in range(len(header))]
    right = {0, 4, 5}
    lines = []
    for row in rows:
        cells = [cell.rjust(w) if c in right else cell.ljust(w)
                 for c, (cell, w) in enumerate(zip(row, widths))]
        lines.append("  ".join(cells).rstrip())
    for job, r in zip(result.manifest.jobs, result.jobs):
        if r.failed and r.status != "skipped" and r.message:
            where = f" (line {job.line})" if job.line is not None else ""
            lines.append(f"{job.path}{where}: {r.status}: {r.message}")
    counts = ", ".join(f"{n} {s.replace('_', ' ')}" for s, n in result.counts.items() if n)
    mode = "dry run, nothing written; " if result.dry_run else ""
    plural = "s" if result.workers != 1 else ""
    lines.append(f"{len(result.jobs)} job{'s' if len(result.jobs) != 1 else ''}: {counts} "
                 f"({mode}{result.seconds:.2f} s, {result.workers} worker{plural})")
    return "\n".join(lines) + "\n"


def summary_json(result: BatchResult) -> dict:
    """The JSON summary. Everything that depends on the run rather than on the inputs (times,
    the number of workers) is under the one key `timings`, so a CI can drop it and compare."""
    jobs = []
    for job, r in zip(result.manifest.jobs, result.jobs):
        jobs.append({
            "index": job.index,
            "line": job.line,
            **{k: job.given.get(k) for k in PATH_KEYS},
            "tol": job.tol,
            "max_residual_px": job.max_residual_px,
            "status": r.status,
            "message": r.message,
            "edit_status": r.edit_status,
            "edits": r.edits,
            "residual_px": r.residual_px,
            "golden_diff": r.golden,
            "warnings": list(r.warnings),
            "written": list(r.written),
        })
    return {
        "sketchimo_batch_summary": SUMMARY_VERSION,
        "manifest": result.manifest.path,
        "dry_run": result.dry_run,
        "ok": result.ok,
        "counts": result.counts,
        "jobs": jobs,
        "timings": {"total_s": result.seconds, "workers": result.workers,
                    "jobs": [{"index": r.index, "seconds": r.seconds} for r in result.jobs]},
    }


def summary_json_text(result: BatchResult) -> str:
    """`summary_json` as stable text: fixed indentation, a final newline."""
    return strict_json(summary_json(result), indent=2) + "\n"


def index_html(result: BatchResult) -> str:
    """The batch's HTML index: a row per job (thumbnail, status, residuals, time, link)."""
    from .report.pictures import index_page
    from .report.report import gate_text

    rows = []
    for job, r in zip(result.manifest.jobs, result.jobs):
        edits = (r.report or {}).get("edits", [])
        before = [e["residual_px"]["before"]["max"] for e in edits]
        gates = "; ".join(f"edit {e['edit']}: {gate_text(e['gate'])}, {e['status']}"
                          for e in edits if "gate" in e) or None
        written = page_name(job) in r.written
        rows.append({"name": f"{job.index}: {job.given.get('output')}", "status": r.status,
                     "error": r.message if r.failed else None,
                     "residual_before": max(before) if before else None,
                     "residual_after": r.residual_px, "gate": gates, "seconds": r.seconds,
                     "thumbnail": r.thumbnail if written else None,
                     "report": page_name(job) if written else None})
    return index_page(rows, f"SketchiMo batch: {result.manifest.path}")
