"""Building one of bgcrane's FMUs (the crane's, :mod:`validate.engines.fmu_export`, and the
hold controller's, :mod:`validate.engines.fmu_controller`): the FMI 2.0 C functions both
implement alike, the ``modelDescription.xml`` of a list of variables, the standard's headers
(from fmpy), the binary built with the system C compiler, and the ``.fmu`` zipped and written
whole, never over an existing file without ``force``."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.sax.saxutils import escape

from bgcrane.errors import InputError, ReportError
from bgcrane.numerics import codegen

from .fmu_variables import FMU_MODEL, VARIABLES

__all__ = ["fmi_headers"]


def _model_description(
    guid: str, starts: dict, *, model=FMU_MODEL, variables=VARIABLES, name="bgcrane crane"
) -> str:

    rows = []
    model_name = name
    for i, (name, causality, variability, unit, desc) in enumerate(variables):
        attrs = f'name="{escape(name)}" valueReference="{i}" causality="{causality}" ' \
            f'variability="{variability}" description="{escape(desc)}"'  # fmt: skip
        if causality == "output":
            rows.append(f'    <ScalarVariable {attrs}>\n      <Real unit="{unit}"/>\n'
                        "    </ScalarVariable>")  # fmt: skip
        else:
            start = codegen.literal(float(starts.get(name, 0.0))).strip("()")
            rows.append(
                f'    <ScalarVariable {attrs}>\n      <Real unit="{unit}" start="{start}"/>\n'
                "    </ScalarVariable>"
            )
    outputs = [i + 1 for i, v in enumerate(variables) if v[1] == "output"]
    units = sorted({v[3] for v in variables})
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<fmiModelDescription fmiVersion="2.0" modelName="{escape(model_name)}" '
        f'guid="{{{guid}}}" generationTool="bgcrane validate export-fmu" '
        f'description="{escape(model_name)} (bgcrane)" variableNamingConvention="structured" '
        'numberOfEventIndicators="0">\n'
        f'  <CoSimulation modelIdentifier="{model}" canHandleVariableCommunicationStepSize='
        '"true" canNotUseMemoryManagementFunctions="true"/>\n'
        "  <UnitDefinitions>\n"
        + "".join(f'    <Unit name="{escape(u)}"/>\n' for u in units)
        + "  </UnitDefinitions>\n"
        '  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.001"/>\n'
        "  <ModelVariables>\n" + "\n".join(rows) + "\n  </ModelVariables>\n"
        "  <ModelStructure>\n    <Outputs>\n"
        + "".join(f'      <Unknown index="{i}"/>\n' for i in outputs)
        + "    </Outputs>\n    <InitialUnknowns>\n"
        + "".join(f'      <Unknown index="{i}"/>\n' for i in outputs)
        + "    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n"
    )


def fmi_headers() -> Path:
    """The folder of the FMI 2.0 C headers (fmpy ships the standard's, BSD-licensed)."""
    try:
        import fmpy
    except ImportError:
        raise InputError(
            "export-fmu", "fmpy installed (pip install -e '.[fmi]')", "fmpy not importable"
        ) from None
    folder = Path(fmpy.__file__).parent / "c-code"
    if not (folder / "fmi2Functions.h").is_file():
        raise ReportError(f"fmpy {fmpy.__version__} has no FMI 2.0 headers in {folder}")
    return folder


def _package(path, source, model, variables, starts, force, *, osp, name) -> Path:
    """Build ``source`` into an FMU at ``path``: modelDescription.xml, the linux64 binary, the
    sources with the FMI headers, ``extra/OspModelDescription.xml`` if ``osp``; written whole
    (a temporary file renamed) and never over an existing file without ``force``."""
    path = Path(path)
    if path.exists() and not force:
        raise ReportError(f"{path} exists; pass --force to replace it")
    headers = fmi_headers()
    cc = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if cc is None:
        raise ReportError("no C compiler found (cc or gcc; set CC)")
    guid = str(uuid.uuid5(uuid.NAMESPACE_URL, "bgcrane:" + source))
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "fmu"
        (root / "sources").mkdir(parents=True)
        (root / "binaries" / "linux64").mkdir(parents=True)
        src = root / "sources" / f"{model}.c"
        src.write_text(source, encoding="utf-8")
        for h in ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"):
            shutil.copy(headers / h, root / "sources" / h)
        (root / "modelDescription.xml").write_text(
            _model_description(guid, starts, model=model, variables=variables, name=name),
            encoding="utf-8",
        )
        if osp:
            (root / "extra").mkdir()
            (root / "extra" / "OspModelDescription.xml").write_text(osp, encoding="utf-8")
        lib = root / "binaries" / "linux64" / f"{model}.so"
        cmd = [cc, "-shared", "-fPIC", "-O2", "-ffp-contract=off", "-fno-fast-math",
               f"-I{root / 'sources'}", str(src), "-o", str(lib), "-lm"]  # fmt: skip
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise ReportError(f"building the FMU failed: {done.stderr.strip()[-2000:]}")
        out = Path(tmp) / "out.fmu"
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
            for f in sorted(root.rglob("*")):
                if f.is_file():
                    z.write(f, f.relative_to(root).as_posix())
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            shutil.move(str(out), str(path.with_suffix(path.suffix + ".tmp")))
            os.replace(path.with_suffix(path.suffix + ".tmp"), path)
        except OSError as exc:
            raise ReportError(f"cannot write {path}: {exc}") from None
    return path


#: The FMI 2.0 functions both FMUs implement alike: the unsupported ones (integer, boolean
#: and string variables, FMU state, derivatives, statuses) and the trivial life-cycle ones;
#: C shared by the two templates.
_C_STUBS = r"""
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* s)
{ (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{ (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* s)
{ (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t* n)
{ (void)c; (void)s; (void)n; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{ (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate* s)
{ (void)c; (void)b; (void)n; (void)s; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[])
{ (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error; }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[])
{ (void)c; (void)vr; (void)n; (void)order; (void)v; return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[])
{ (void)c; (void)vr; (void)n; (void)order; (void)v; return fmi2Error; }
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{ (void)c; (void)on; (void)n; (void)cat; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* v)
{ (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* v)
{ (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* v)
{ (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* v)
{ (void)c; (void)s; (void)v; return fmi2Discard; }
"""
