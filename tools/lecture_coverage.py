"""Write docs/lecture-coverage.md: the lecture's 35 items, covered / partly / missing, derived from
the claims registry (comparison.course.coverage). Run from the repository root:

    PYTHONPATH=. python3 tools/lecture_coverage.py [--check]

--check: exit 1 when the file differs from what the registry gives (what the test checks).
"""

from __future__ import annotations

import sys
from pathlib import Path

from comparison.course.coverage import coverage_markdown

TARGET = Path(__file__).resolve().parents[1] / "docs" / "lecture-coverage.md"


def main() -> int:
    text = coverage_markdown()
    if "--check" in sys.argv[1:]:
        same = TARGET.is_file() and TARGET.read_text(encoding="utf-8") == text
        print(f"{TARGET}: {'up to date' if same else 'differs from the registry'}")
        return 0 if same else 1
    TARGET.write_text(text, encoding="utf-8")
    print(f"wrote {TARGET}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
