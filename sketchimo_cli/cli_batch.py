"""`sketchimo batch` and `sketchimo warm`: the commands over a manifest of jobs."""

from __future__ import annotations

import contextlib
import os
import signal
import sys

import click

from . import signals
from .backends import BACKENDS
from .cli_common import (
    api,
    interrupted_line,
    manifest_errors,
    manifest_or_exit,
    note,
    warn_lines,
)
from .errors import InputError
from .fileio import STDOUT, OutputError, output_set, write_stdout

_BACKEND_HELP = "; ".join(f"{b.name}: {b.summary}" for b in BACKENDS.values())


@click.command("batch")
@click.argument("manifest_path", metavar="MANIFEST", type=click.Path(dir_okay=True, readable=False))
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=1, show_default=True,
              help="Jobs at a time (1: in this process, one after another).")
@click.option("--keep-going", is_flag=True, help="Run every job even after one fails.")
@click.option("--dry-run", is_flag=True,
              help="Check every job and build its sketch spaces; write nothing.")
@click.option("--scheduler", default=None, metavar="local[:N]|tcp://HOST:PORT|FILE",
              help="Run the jobs on Dask: a local cluster of N worker processes, a running "
                   "scheduler, or its scheduler file (needs sketchimo-cli[dask]; --jobs is "
                   "then unused).")
@click.option("--backend", type=click.Choice(list(BACKENDS)), default=None,
              help=f"Where the jobs run: {_BACKEND_HELP} (default: dask with --scheduler, "
                   "pool with --jobs > 1, else inprocess).")
@click.option("--junit", "junit_path", default=None,
              help="JUNIT.xml: one testcase per job, for CI test reports.")
@click.option("--strict", is_flag=True,
              help="A job with any warning fails (status warned); a failed job writes no BVH.")
@click.option("--html-dir", "--html", "html_dir", default=None,
              type=click.Path(file_okay=False),
              help="DIR: each job's HTML report and an index.html linking them all (the "
                   "manifest's html_dir; --html is the older spelling).")
@click.option("-q", "--quiet", is_flag=True,
              help="No progress bar or table on stderr, and only a failed job's warnings (the "
                   "summary keeps every warning).")
def batch_command(manifest_path: str, jobs: int, keep_going: bool, dry_run: bool,
                  scheduler: str | None, backend: str | None, junit_path: str | None,
                  strict: bool, html_dir: str | None, quiet: bool) -> None:
    """Run the edit jobs of a YAML manifest (stroke_specs/BATCH.md); print a JSON summary
    (exit 1: a job failed; 2: a bad manifest, nothing run)."""
    from . import backends

    chosen = backends.choose(backend, jobs, scheduler)
    if chosen.name != "pool":
        backends.release_early()  # started from the command line's words (entry)
    chosen.prepare(jobs)  # e.g. the pool's workers
    click.get_current_context().call_on_close(chosen.release)  # if no batch took them
    from . import batch as batch_mod  # (while the pool's workers import the editor)
    manifest = manifest_or_exit(manifest_path)
    if junit_path is not None:
        if junit_path == STDOUT:
            raise InputError("--junit", "give a file: stdout carries the JSON summary")
        _check_junit_path(junit_path, manifest_path, manifest.jobs)
    if html_dir is not None and not os.path.isdir(html_dir):
        raise InputError(html_dir, "--html-dir folder does not exist")
    with click.progressbar(length=len(manifest.jobs), label="batch", file=sys.stderr,
                           hidden=quiet or not sys.stderr.isatty()) as bar:
        def progress(done: int, total: int, result) -> None:
            bar.update(1)

        index_error = None
        try:
            result = batch_mod.run_batch(manifest, jobs, keep_going, dry_run, progress, strict,
                                         scheduler, html_dir=html_dir, backend=backend)
        except batch_mod.IndexWriteError as exc:  # raised below, after the summary
            result, index_error = exc.result, exc
    if result.interrupted is None and signals.pending() is not None:
        result.interrupted = signals.pending()  # came as the batch ended
    failure = None
    if result.interrupted is None:
        try:  # the jobs have run: a signal now waits for these lines, then the summary says it
            with signals.deferred():
                failure = _lines_and_junit(result, index_error, junit_path, quiet)
        except signals.Interrupted as exc:
            result.interrupted = exc.signum
        except Exception:  # (a bug) the jobs' summary still comes first
            with contextlib.suppress(OutputError):
                write_stdout(batch_mod.summary_json_text(result))
            raise
    summary = batch_mod.summary_json_text(result)
    if result.interrupted is not None:  # one line; the summary says which jobs completed
        done = sum(job.status != "skipped" for job in result.jobs)
        interrupted_line(signal.Signals(result.interrupted).name,
                         f"{done} of {len(result.jobs)} jobs completed, the rest not run")
        with contextlib.suppress(OutputError):  # stdout gone too: the exit code says it
            write_stdout(summary)
        sys.exit(result.exit_code)
    write_stdout(summary)  # printed even when --junit or the HTML index failed (exit 2)
    if failure is not None:
        raise failure
    sys.exit(result.exit_code)


def _lines_and_junit(result, index_error, junit_path: str | None,
                     quiet: bool) -> OutputError | None:
    """A finished batch's warnings and table on stderr and its --junit file; returns the
    error to raise once the summary is printed (--junit or the HTML index not written)."""
    from . import batch as batch_mod

    for job in result.jobs:  # -q: only a failed job's warnings (they may say why), as edit -q
        if job.failed or not quiet:
            warn_lines([f"jobs[{job.index}]: {line}" for line in job.warnings])
    if not quiet:
        note(batch_mod.summary_table(result), nl=False)
    if junit_path is not None:
        from .report.junit import junit_xml

        try:
            with output_set() as out:
                out.add(junit_path, junit_xml(result))
        except OutputError as exc:
            return exc
    return index_error


def _check_junit_path(junit_path: str, manifest_path: str, jobs: list) -> None:
    """--junit may replace neither an input (the manifest, a job's clip, spec or golden)
    nor a file a job writes."""
    api.check_output_path(junit_path, [manifest_path] + [
        path for job in jobs for path in (job.clip, job.spec, job.golden) if path])
    target = os.path.realpath(junit_path)
    for job in jobs:
        for path in (job.output, job.report, job.html, job.page):
            if path and os.path.realpath(path) == target:
                raise InputError(junit_path, f"--junit is also written by {job.path}")


@click.command()
@click.argument("clips", nargs=-1, metavar="CLIP...")
@click.option("--spec", "specs", multiple=True,
              help="A spec the clips will be edited with (repeatable): each clip with each.")
@click.option("--manifest", "manifest_path", default=None,
              help="MANIFEST.yaml: every job's clip and spec (besides any CLIP --spec).")
@click.option("-q", "--quiet", is_flag=True, help="No line per clip on stderr.")
def warm(clips: tuple[str, ...], specs: tuple[str, ...], manifest_path: str | None,
         quiet: bool) -> None:
    """Compile ahead of time the solver kernels that editing CLIPs with the specs needs
    (each edit is run once and discarded; the kernels stay in the cache, see the README)."""
    def report(item: dict) -> None:
        if not quiet:
            note(f"warm: {item['clip']} + {item['spec']}: {item['new_kernels']} new "
                 f"kernel file(s) in {item['cache']} ({item['seconds']:.2f} s)")

    with manifest_errors():
        api.warm_kernels(clips, specs, manifest_path, report)
