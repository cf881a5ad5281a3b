/* The FMI 2.0 co-simulation functions both standalone pathfollow FMUs share: pathfollow_fmu.c (a controller)
   and plant_fmu.c (the dual-track plant). Instance life cycle, logging, the mode functions, the status
   inquiries and every capability their modelDescription declares false.

   Include it after the FMU's Instance type, which has the fields cb, logging, name, mode, time and r (its Real
   variables, PF_N_REALS of them), and with PF_MODEL_IDENTIFIER, PF_GUID and PF_N_REALS defined; the FMU then defines three hooks:
     pf_start_values(c)         the variables' start values (fmi2Instantiate, fmi2Reset);
     pf_exit_initialization(c)  what fmi2ExitInitializationMode computes (a law's reset, a plant's initial state);
     pf_reset_state(c)          what fmi2Reset clears besides the start values.
   The FMI 2.0 headers are the Modelica Association's (2-clause BSD, see LICENSE-FMI.txt). */

enum { PF_INSTANTIATED, PF_INITIALIZATION, PF_STEPPING, PF_TERMINATED, PF_ERROR };

static void pf_start_values(Instance *c);
static void pf_exit_initialization(Instance *c);
static void pf_reset_state(Instance *c);

static void pf_log(Instance *c, fmi2Status status, const char *category, const char *fmt, ...) {
    char message[512];
    va_list args;
    if (c == NULL || c->cb.logger == NULL) return;
    if (status == fmi2OK && !c->logging) return;
    va_start(args, fmt);
    vsnprintf(message, sizeof message, fmt, args);
    va_end(args);
    c->cb.logger(c->cb.componentEnvironment, c->name, status, category, "%s", message);
}

/* ---------------------------------------------------------------- inquiry, instances */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t n, const fmi2String categories[]) {
    Instance *c = (Instance *)comp;
    (void)n;
    (void)categories;
    if (c == NULL) return fmi2Error;
    c->logging = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *c;
    (void)resources;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL) return NULL;
    if (type != fmi2CoSimulation) {
        if (functions->logger) functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                                                 "%s is a co-simulation FMU only (fmi2Type %d asked)", PF_MODEL_IDENTIFIER, (int)type);
        return NULL;
    }
    if (guid == NULL || strcmp(guid, PF_GUID) != 0) {
        if (functions->logger) functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                                                 "GUID %s does not match this binary's %s", guid ? guid : "(null)", PF_GUID);
        return NULL;
    }
    c = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    if (c == NULL) return NULL;
    memset(c, 0, sizeof *c);
    c->cb = *functions;
    c->logging = loggingOn ? 1 : 0;
    snprintf(c->name, sizeof c->name, "%s", instanceName ? instanceName : PF_MODEL_IDENTIFIER);
    pf_start_values(c);
    c->mode = PF_INSTANTIATED;
    pf_log(c, fmi2OK, "logAll", "instantiated %s", PF_MODEL_IDENTIFIER);
    return (fmi2Component)c;
}

void fmi2FreeInstance(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    fmi2CallbackFreeMemory release;
    if (c == NULL) return;
    release = c->cb.freeMemory;
    memset(c, 0, sizeof *c);
    release(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *c = (Instance *)comp;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (c == NULL) return fmi2Error;
    c->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (c == NULL) return fmi2Error;
    c->mode = PF_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (c == NULL) return fmi2Error;
    pf_exit_initialization(c);
    c->mode = PF_STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (c == NULL) return fmi2Error;
    c->mode = PF_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (c == NULL) return fmi2Error;
    pf_start_values(c);
    pf_reset_state(c);
    c->time = 0.0;
    c->mode = PF_INSTANTIATED;
    return fmi2OK;
}

/* ---------------------------------------------------------------- Real variables (set: the FMU's own checks) */

#define PF_CHECK_VR(vr, n, what)                                                                                  \
    if ((long)(vr) >= (long)(n)) {                                                                                  \
        pf_log(c, fmi2Error, "logStatusError", "no %s variable has value reference %u", what, (unsigned)(vr));    \
        return fmi2Error;                                                                                         \
    }

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *c = (Instance *)comp;
    size_t k;
    if (c == NULL || (nvr > 0 && (vr == NULL || value == NULL))) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        PF_CHECK_VR(vr[k], PF_N_REALS, "Real");
        value[k] = c->r[vr[k]];
    }
    return fmi2OK;
}

/* ---------------------------------------------------------------- not supported (capability flags false) */

static fmi2Status pf_unsupported(fmi2Component comp, const char *what) {
    pf_log((Instance *)comp, fmi2Error, "logStatusError", "%s is not supported by this FMU", what);
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return pf_unsupported(c, "fmi2GetFMUstate"); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)s; return pf_unsupported(c, "fmi2SetFMUstate"); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return pf_unsupported(c, "fmi2FreeFMUstate"); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { (void)s; (void)n; return pf_unsupported(c, "fmi2SerializedFMUstateSize"); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { (void)s; (void)b; (void)n; return pf_unsupported(c, "fmi2SerializeFMUstate"); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { (void)b; (void)n; (void)s; return pf_unsupported(c, "fmi2DeSerializeFMUstate"); }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return pf_unsupported(c, "fmi2GetDirectionalDerivative");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return pf_unsupported(c, "fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return pf_unsupported(c, "fmi2GetRealOutputDerivatives");
}
fmi2Status fmi2CancelStep(fmi2Component c) { return pf_unsupported(c, "fmi2CancelStep (doStep never returns fmi2Pending)"); }

/* ---------------------------------------------------------------- status */

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    if (c == NULL || value == NULL) return fmi2Error;
    if (s != fmi2DoStepStatus) return pf_unsupported(c, "this status kind");
    *value = fmi2OK;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    Instance *c = (Instance *)comp;
    if (c == NULL || value == NULL) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return pf_unsupported(comp, "this status kind");
    *value = c->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) { (void)s; (void)value; return pf_unsupported(c, "fmi2GetIntegerStatus"); }

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *c = (Instance *)comp;
    if (c == NULL || value == NULL) return fmi2Error;
    if (s != fmi2Terminated) return pf_unsupported(comp, "this status kind");
    *value = c->mode == PF_TERMINATED ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) { (void)s; (void)value; return pf_unsupported(c, "fmi2GetStringStatus"); }
