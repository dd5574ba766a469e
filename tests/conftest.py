"""Hooks of the whole test run. They live here, not in tests/blender/conftest.py, because under
pytest-xdist (`-n auto`) only the controller prints the summary, and it loads this file (the
conftest of the path it was given) but never the Blender tests' own, which only the workers
collect.
"""

import re


def pytest_terminal_summary(terminalreporter):
    """One line per Blender line that ran (the ids' [blender5.3], [debian-sid]): its tests' outcomes."""
    counts = {}
    for outcome in ("passed", "failed", "error", "skipped", "xfailed", "xpassed"):
        for report in terminalreporter.stats.get(outcome, []):
            if found := re.search(r"\[(blender[\d.]+|debian-\w+)", report.nodeid):
                line = counts.setdefault(found.group(1), {})
                line[outcome] = line.get(outcome, 0) + 1
    for line, outcomes in counts.items():
        terminalreporter.write_line(f"{line}: " + ", ".join(f"{n} {outcome}" for outcome, n in outcomes.items()))
