"""The stress suite's table for docs/BENCHMARKS.md: failed pixels and max alpha error
per case and method (tests/test_stress.py's cases), written to bench/stress_results.json.

    .venv/bin/python bench/stress_bench.py
"""

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

import test_stress  # noqa: E402  (needs tests/ on the path)


def main():
    table = test_stress.results_table()
    out = Path(__file__).with_name("stress_results.json")
    out.write_text(json.dumps(table, indent=1))
    print(test_stress.markdown(table))
    print(f"\nwritten {out}")


if __name__ == "__main__":
    main()
