"""A third party's FMU that answers a step with fmi2Discard (``Discarding.fmu``), built here from C.

Co-simulation, FMI 2.0, one output ``u``: the time its outputs hold (so that a row shows which time it
took ``u`` from).  From the step that starts at ``discardAt`` on, ``fmi2DoStep`` returns fmi2Discard;
``fmi2GetRealStatus(fmi2LastSuccessfulTime)`` is then ``t + reached * h`` (0: the step's start, as a
component that did not move returns it), and ``fmi2GetBooleanStatus(fmi2Terminated)`` is
``terminate``.  Further outputs of any names may be asked for (``outputs``): each is its value
reference, 4, 5, ...  Not a model of anything: an FMU as a tool of someone else's may behave.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

SOURCE = r"""
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

typedef struct { double t, u, discard_at, reached, terminate; int discarded; } Ctl;

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[])
{ (void)c; (void)on; (void)n; (void)cats; return fmi2OK; }
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging)
{
    (void)name; (void)type; (void)guid; (void)location; (void)cb; (void)visible; (void)logging;
    Ctl *c = calloc(1, sizeof *c);
    if (c) { c->discard_at = 0.05; }
    return c;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol, fmi2Real tolerance, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop)
{ (void)tol; (void)tolerance; (void)stop_defined; (void)stop; ((Ctl *)c)->t = start; ((Ctl *)c)->u = start; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    Ctl *s = c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) { case 0: v[i] = s->u; break; case 1: v[i] = s->discard_at; break;
                         case 2: v[i] = s->reached; break; case 3: v[i] = s->terminate; break;
                         default: if (vr[i] > 99) return fmi2Error; v[i] = (double)vr[i]; }
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    Ctl *s = c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) { case 1: s->discard_at = v[i]; break; case 2: s->reached = v[i]; break;
                         case 3: s->terminate = v[i]; break; default: return fmi2Error; }
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{ (void)c; (void)s; (void)n; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{ (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
{ (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[])
{ (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error; }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[])
{ (void)c; (void)vr; (void)n; (void)order; (void)v; return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[])
{ (void)c; (void)vr; (void)n; (void)order; (void)v; return fmi2Error; }
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{
    Ctl *s = c;
    (void)no_prior;
    if (t >= s->discard_at - 1e-12) {
        s->discarded = 1;
        s->t = t + s->reached * h;
        s->u = s->t;
        return fmi2Discard;
    }
    s->t = t + h;
    s->u = s->t;
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v)
{ if (k != fmi2LastSuccessfulTime) return fmi2Discard; *v = ((Ctl *)c)->t; return fmi2OK; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v)
{ if (k != fmi2Terminated) return fmi2Discard; *v = ((Ctl *)c)->terminate != 0.0; return fmi2OK; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { (void)c; (void)k; (void)v; return fmi2Discard; }
"""

MODEL = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Discarding" guid="{6c1d3b5e-8b52-4a6e-9d0e-discarding00}"
    description="Answers a step with fmi2Discard from discardAt on" variableNamingConvention="flat"
    numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Discarding" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="output" variability="continuous" initial="exact"
        description="The time the outputs hold"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="discardAt" valueReference="1" causality="parameter" variability="fixed"
        description="The first step answered with fmi2Discard starts here"><Real start="0.05"/></ScalarVariable>
    <ScalarVariable name="reached" valueReference="2" causality="parameter" variability="fixed"
        description="fmi2LastSuccessfulTime of a discarded step, as a fraction of it"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="terminate" valueReference="3" causality="parameter" variability="fixed"
        description="fmi2Terminated after a discard (1) or not (0)"><Real start="0"/></ScalarVariable>
{more}  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/>{unknowns}</Outputs></ModelStructure>
</fmiModelDescription>
"""
MORE = """    <ScalarVariable name="{name}" valueReference="{vr}" causality="output" variability="continuous"
        initial="exact" description="Output {name}"><Real start="{vr}"/></ScalarVariable>
"""


def build(folder: Path, outputs: tuple[str, ...] = ()) -> Path | None:
    """``Discarding.fmu`` built in ``folder`` (None: no C compiler), with the further ``outputs``."""
    cc = os.environ.get("CC", "cc")
    if shutil.which(cc) is None:
        return None
    import fmpy

    folder.mkdir(parents=True, exist_ok=True)
    source = folder / "discarding.c"
    source.write_text(SOURCE)
    library = folder / "Discarding.so"
    subprocess.run([cc, "-std=c99", "-shared", "-fPIC", "-Wall", "-Wextra", "-Werror",
                    f"-I{Path(fmpy.__file__).parent / 'c-code'}", str(source), "-o", str(library)], check=True)
    fmu = folder / "Discarding.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        from xml.sax.saxutils import quoteattr

        more = "".join(MORE.format(name=quoteattr(name)[1:-1], vr=4 + k) for k, name in enumerate(outputs))
        unknowns = "".join(f'<Unknown index="{5 + k}"/>' for k in range(len(outputs)))
        z.writestr("modelDescription.xml", MODEL.replace("{more}", more).replace("{unknowns}", unknowns))
        z.write(library, "binaries/linux64/Discarding.so")
    return fmu
