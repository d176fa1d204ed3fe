"""Per-model summaries of the seed bond graphs, for the JSON results of ``validate``, and
their diagrams drawn to files."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bgcrane.bondgraph.causality import assign_causality
from bgcrane.bondgraph.diagram import draw
from bgcrane.errors import ReportError
from bgcrane.graphs.seed import seed_graphs

__all__ = ["save_diagrams", "summaries"]


def summaries(model_name: str, *, model: Any = None, extra=()) -> list[dict]:
    """One entry per seed bond graph of a shipped model, with its causality diagnostics.

    Args:
        model_name: 'pendulum', 'arm' or 'crane'.
        model: the loaded Model (default ``bgcrane.load(model_name)``).
        extra: more graphs to summarize after the seed's (e.g. the model on a moving base,
            :data:`bgcrane.graphs.BASE_GRAPHS_BY_MODEL`).

    Returns:
        A list of dicts with the keys ``name`` (str), ``states`` (int, the number of states of
        the explicit equations), ``derivative_causality`` (names of the elements in derivative
        causality, empty when none), ``algebraic_loops`` (names of the elements in algebraic
        loops, empty when none), and extras: ``description``, ``integral_ports``,
        ``derivative_ports``, ``arbitrary_choices``, ``loops``, ``elements``, ``bonds``,
        ``strokes`` (bond name -> the port at its causal stroke).
    """
    out = []
    for g in [*seed_graphs(model_name, model), *extra]:
        a = assign_causality(g)
        d = a.summary()
        d["description"] = g.description
        d["strokes"] = a.stroke_table()
        out.append(d)
    return out


def save_diagrams(
    model_name: str,
    directory: str | Path,
    *,
    model: Any = None,
    dpi: int = 150,
    overwrite: bool = False,
    extra=(),
) -> list[Path]:
    """Draw every seed graph of a shipped model (and ``extra`` graphs) to
    ``directory/<graph name>.png``.

    Args:
        model_name: 'pendulum', 'arm' or 'crane'.
        directory: output folder (created if missing).
        model: the loaded Model (default ``bgcrane.load(model_name)``).
        dpi: resolution [dots per inch].
        overwrite: replace existing files; otherwise an existing file raises.

    Returns:
        The paths written.

    Raises:
        ReportError: a file exists and ``overwrite`` is False, or cannot be written.
    """
    out_dir = Path(directory)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for g in [*seed_graphs(model_name, model), *extra]:
        path = out_dir / f"{g.name}.png"
        if path.exists() and not overwrite:
            raise ReportError(f"{path} exists; pass overwrite=True to replace it")
        fig = draw(g, assign_causality(g))
        try:
            fig.savefig(path, dpi=dpi)
        except OSError as exc:
            raise ReportError(f"cannot write {path}: {exc}") from None
        paths.append(path)
    return paths
