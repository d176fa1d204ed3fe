"""The JSON results of a run: ``--json FILE`` and ``results.json``, in the layout of
``validate/results.schema.json``."""

from __future__ import annotations

import json

from .provenance import environment

__all__ = ["SCHEMA_VERSION", "dumps", "results_document"]

#: The version of ``validate/results.schema.json`` the document follows.
SCHEMA_VERSION = 1


def results_document(runs, opts, audit: list[dict] | None = None) -> dict:
    """The deterministic JSON results of a run (same command and seed → same bytes)."""

    checks = [c for r in runs for c in r.checks]
    failed = sum(not c.passed for c in checks)
    return {
        "schema_version": SCHEMA_VERSION,
        "tool": "bgcrane validate",
        "passed": all(r.passed for r in runs),
        "options": {
            "samples": opts.samples,
            "seed": opts.seed,
            "duration_s": opts.duration_s,
            "dt_s": opts.dt_s,
            "integrator": opts.integrator,
            **({"stages": list(opts.stages)} if opts.stages is not None else {}),
        },
        "summary": {
            "checks": len(checks),
            "passed": len(checks) - failed,
            "failed": failed,
            "stage_failures": sum(len(r.failures) for r in runs),
        },
        "environment": environment(),
        "models": [r.as_dict() for r in runs],
        "audit": audit,
    }


def dumps(doc: dict) -> str:
    """The document as the bytes of ``results.json`` (and ``--json``)."""
    return (
        json.dumps(
            doc, indent=2, sort_keys=False, ensure_ascii=False, allow_nan=False, default=float
        )
        + "\n"
    )
