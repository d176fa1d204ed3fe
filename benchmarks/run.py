"""Benchmarks of bgcrane against Pinocchio and MuJoCo: ``python -m benchmarks.run [--quick]
[--json FILE]`` from the repository root.

The measurements live in :mod:`validate.stages.performance`, so that the report can show a quick
version of them too; this module is the command.
"""

from __future__ import annotations

import sys

from validate.stages.performance import KEYS, format_table, main, read_results, run

__all__ = ["KEYS", "format_table", "main", "read_results", "run"]

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
