"""JUnit XML of a batch run, for CI systems: one testcase per job.

A failed edit (regression, residual over the limit, solver failure, a warning under --strict)
is a <failure>, bad input or a crash an <error>, a job not run <skipped/>. Each testcase
carries its figures as <properties>: status, residuals (largest and per edit, pixels), the
golden comparison and the times. The layout is the Jenkins / Ant JUnit format that GitLab,
GitHub, Azure and Jenkins read (tests/fixtures/junit.xsd).
"""

from __future__ import annotations

import re
import socket
import xml.etree.ElementTree as ET
from pathlib import Path

FAILURE_STATUSES = ("residual_over_limit", "solver_failed", "pin_missed", "regression", "warned")
ERROR_STATUSES = ("error",)
# What XML 1.0 cannot hold: control characters and lone surrogates (undecodable bytes of a
# file name or a joint name, as read with surrogateescape).
_NOT_XML = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def _xml(text: str) -> str:
    """Text XML can carry: every character it cannot is written as \\xNN (\\uNNNN)."""
    def escape(m: re.Match) -> str:
        code = ord(m.group(0))
        if 0xDC80 <= code <= 0xDCFF:  # an undecodable byte
            return f"\\x{code - 0xDC00:02x}"
        return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"
    return _NOT_XML.sub(escape, text)


def _seconds(value: float | None) -> str:
    return f"{value or 0.0:.3f}"


def _number(value: float) -> str:
    return f"{value:.6g}"


def junit_xml(result, timestamp: str | None = None) -> str:
    """The JUnit XML text of a `batch.BatchResult` (UTF-8, with its declaration)."""
    manifest = result.manifest
    suite_name = f"sketchimo batch {manifest.path}"
    classname = "sketchimo." + (Path(manifest.path).stem or "batch")
    counts = result.counts
    failures = sum(counts.get(s, 0) for s in FAILURE_STATUSES)
    errors = sum(counts.get(s, 0) for s in ERROR_STATUSES)
    totals = {"tests": str(len(result.jobs)), "failures": str(failures),
              "errors": str(errors), "skipped": str(counts.get("skipped", 0)),
              "time": _seconds(result.seconds)}
    root = ET.Element("testsuites", {"name": "sketchimo", **totals})
    suite = ET.SubElement(root, "testsuite", {"name": suite_name, **totals,
                                              "hostname": socket.gethostname()})
    if timestamp:
        suite.set("timestamp", timestamp)
    props = ET.SubElement(suite, "properties")
    for name, value in (("manifest", manifest.path), ("workers", str(result.workers)),
                        ("backend", getattr(result, "backend", "local")),
                        ("dry_run", str(result.dry_run).lower())):
        ET.SubElement(props, "property", {"name": name, "value": value})
    for job, r in zip(manifest.jobs, result.jobs):
        case = ET.SubElement(suite, "testcase", {
            "name": f"{job.path} {job.given.get('clip', '')} {job.given.get('spec', '')}",
            "classname": classname, "time": _seconds(r.seconds)})
        case_props = ET.SubElement(case, "properties")
        for name, value in _job_properties(job, r):
            ET.SubElement(case_props, "property", {"name": name, "value": value})
        message = r.message or r.status
        if r.status in FAILURE_STATUSES:
            ET.SubElement(case, "failure", {"type": r.status, "message": message}).text = \
                message
        elif r.status in ERROR_STATUSES:
            ET.SubElement(case, "error", {"type": "bad_input" if not message.startswith(
                "internal error") else "crash", "message": message}).text = message
        elif r.status == "skipped":
            ET.SubElement(case, "skipped", {"message": message})
        if r.warnings:
            ET.SubElement(case, "system-err").text = "\n".join(
                f"sketchimo: warning: {w}" for w in r.warnings) + "\n"
    for element in root.iter():
        element.attrib.update({k: _xml(v) for k, v in element.attrib.items()})
        if element.text:
            element.text = _xml(element.text)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=False) \
        .join(['<?xml version="1.0" encoding="UTF-8"?>\n', "\n"])


def _job_properties(job, r) -> list[tuple[str, str]]:
    out = [("status", r.status), ("line", str(job.line) if job.line is not None else ""),
           ("max_residual_px", _number(job.max_residual_px))]
    if r.residual_px is not None:
        out.append(("residual_px", _number(r.residual_px)))
    report = r.report or {}
    for edit in report.get("edits", []):
        after = edit["residual_px"]["after"]
        out += [(f"edit{edit['edit']}.residual_px.max", _number(after["max"])),
                (f"edit{edit['edit']}.residual_px.mean", _number(after["mean"])),
                (f"edit{edit['edit']}.status", edit["status"])]
        if "gate" in edit:  # the figure --max-residual-px gates (issue 10)
            gate = edit["gate"]
            out += [(f"edit{edit['edit']}.gate.figure", gate["figure"]),
                    (f"edit{edit['edit']}.gate.value", _number(gate["value"])),
                    (f"edit{edit['edit']}.gate.limit", _number(gate["limit"]))]
            if "worst" in gate:
                worst = gate["worst"]
                out += [(f"edit{edit['edit']}.gate.worst.frames",
                         f"{worst['frames'][0]}-{worst['frames'][1]}")]
                if worst["joint"] is not None:
                    out.append((f"edit{edit['edit']}.gate.worst.joint", worst["joint"]))
    if r.golden is not None:
        out += [("golden.max", _number(r.golden["max"])), ("golden.tol", _number(r.golden["tol"]))]
    out.append(("time.job_s", _seconds(r.seconds)))
    timings = report.get("timings", {})
    if "total_s" in timings:
        out.append(("time.edit_s", _seconds(timings["total_s"])))
    for i, t in enumerate(timings.get("edits", [])):
        out += [(f"edit{i}.time.{k}", _seconds(v)) for k, v in t.items()
                if isinstance(v, (int, float))]
    return out
