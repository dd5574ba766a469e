"""What every benchmark records about where and how it ran, and how it measures.

* `machine_info`: the machine, the software, the commit and the core build behind a run.
* `run_isolated`: one measurement in a fresh Python process (`python -m bench.measure`
  from the repository root), so that its peak resident memory is its own (not that of the
  largest case before it) and a renderer that crashes (VTK's mappers can) ends that case,
  not the run.
* `reset_peak_rss` / `peak_rss_mb`: the peak resident memory from a chosen moment on.
  Linux keeps the peak (VmHWM) since the process started; loading a dataset makes
  temporaries bigger than the structures a renderer keeps, so the peak is reset after
  loading (writing 5 to /proc/self/clear_refs) and read after rendering.
* `spread`: median, min and max of repeated timings.
"""

from __future__ import annotations

import ctypes
import gc
import hashlib
import importlib
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _status_mb(field: str) -> float:
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024
    raise RuntimeError(f"/proc/self/status has no {field}")


def rss_mb_now() -> float:
    return _status_mb("VmRSS")


def reset_peak_rss() -> float:
    """Restart the peak-RSS count from the current RSS, which it returns (MiB). The heap
    is trimmed first: memory freed after loading would otherwise stay resident and be
    reused unseen by what is measured next."""
    gc.collect()
    ctypes.CDLL("libc.so.6").malloc_trim(0)
    with open("/proc/self/clear_refs", "w") as clear:
        clear.write("5")
    return rss_mb_now()


def peak_rss_mb() -> float:
    """Peak RSS since the last reset_peak_rss (or since the process started), MiB."""
    return _status_mb("VmHWM")


def spread(values: list[float]) -> dict:
    return dict(median=statistics.median(values), min=min(values), max=max(values))


def core_build_id() -> str:
    """Short hash of the installed core's extension module: a rebuild mid-run shows up."""
    import cellcast_core

    digest = hashlib.sha256()
    for library in sorted(Path(cellcast_core.__file__).parent.glob("*.so")):
        digest.update(library.read_bytes())
    return digest.hexdigest()[:12]


def git(*args) -> str | None:
    try:
        return subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def machine_info(threads: int) -> dict:
    cpu = next(
        (line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name")),
        platform.processor() or "unknown",
    )
    import cellcast_core
    import numpy

    try:
        import vtk

        vtk_version = vtk.vtkVersion.GetVTKVersion()
    except ImportError:
        vtk_version = None
    return dict(
        cpu=cpu,
        cores=os.cpu_count(),
        cores_available=len(os.sched_getaffinity(0)),
        threads_requested=threads,
        memory_gb=round(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30, 1),
        os=platform.platform(),
        python=platform.python_version(),
        numpy=numpy.__version__,
        vtk=vtk_version,
        cellcast_core=getattr(cellcast_core, "__version__", None),
        core_build=core_build_id(),
        git_commit=git("rev-parse", "HEAD"),
        git_dirty=bool(git("status", "--porcelain")),
        date=time.strftime("%Y-%m-%d %H:%M:%S %z"),
        load_average_start=os.getloadavg(),  # other work on the machine skews the times
    )


def run_isolated(function, *, core_site: str | None = None, **kwargs) -> dict:
    """`function(**kwargs)` (a function of a bench module) in a fresh process: its JSON-able
    dict result, or {"error": ...} saying how the child died. Keyword arguments and the
    result travel as JSON, so paths are passed as strings. `core_site`, a folder holding
    another build of cellcast_core, is imported by the child instead of the installed one
    (to measure a core before a change beside the one after it)."""
    module = function.__module__
    if module == "__main__":  # a bench module run with -m: the child imports it by its name
        module = sys.modules["__main__"].__spec__.name
    with tempfile.NamedTemporaryFile("r", suffix=".json") as out:
        child = [sys.executable, "-m", "bench.measure", module, function.__name__, json.dumps(kwargs), out.name]
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, (core_site, os.environ.get("PYTHONPATH")))))
        done = subprocess.run(child, capture_output=True, text=True, cwd=REPO, env=env)
        text = Path(out.name).read_text()
    if done.returncode != 0 or not text:
        tail = done.stderr.strip().splitlines()[-3:]
        how = f"killed by signal {-done.returncode}" if done.returncode < 0 else f"exit status {done.returncode}"
        return dict(error=f"{module}.{function.__name__} crashed ({how}): {' / '.join(tail)}")
    return json.loads(text)


def _child_main(module: str, function: str, kwargs: str, out: str) -> None:
    result = getattr(importlib.import_module(module), function)(**json.loads(kwargs))
    Path(out).write_text(json.dumps(result))


if __name__ == "__main__":
    _child_main(*sys.argv[1:5])
