"""The benchmark: time, memory and accuracy of the core's methods and VTK's mappers, and
the report docs/BENCHMARKS.md. Run from the repository root, as a package:

    tools/bench.sh [--quick]                     # sets up, runs python -m bench.run_all
    .venv/bin/python -m bench.run_all --report-only
    .venv/bin/python -m bench.<part> --help      # paper_bench, accuracy_bench, ...

What it renders comes from fixtures/ (meshes with analytic answers, the stress cases,
cameras, stand-in grids), shared with the tests; docs/BENCHMARKS.template.md holds the
report's prose, bench/report.py fills in the tables, numbers and charts.
"""
