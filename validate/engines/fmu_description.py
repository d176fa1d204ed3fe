"""Someone else's FMU's declared variables: its ``modelDescription.xml`` read by fmpy (the
XML only: no binary of the FMU is loaded; running it is :mod:`.fmu_sandbox`'s, in a child
process). fmpy is the optional extra ``fmi``: imported when a map is checked."""

from __future__ import annotations

from pathlib import Path

from bgcrane.errors import ModelFileError

__all__ = ["declared_variables"]


def declared_variables(fmu_path: Path) -> dict[str, tuple[str, str, str | None]]:
    """name → (causality, type, unit or None) from the FMU's modelDescription.xml (fmpy, an
    optional extra, imported here)."""
    from fmpy import read_model_description

    try:
        md = read_model_description(str(fmu_path), validate=False)
    except Exception as exc:  # not a zip, no modelDescription.xml, bad XML
        raise ModelFileError(fmu_path, f"not a readable FMU: {exc}") from None
    if md.coSimulation is None:
        raise ModelFileError(fmu_path, "no co-simulation interface (model exchange only)")
    out = {}
    for v in md.modelVariables:
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
        out[v.name] = (v.causality, v.type, unit)
    return out
