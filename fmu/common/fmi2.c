/*
 * FMI 2.0 Co-Simulation wrapper around a model (model.h). Only Real
 * variables exist; Integer/Boolean/String calls with variables are errors.
 * Errors and warnings always reach the importer's logger; event messages
 * only when logging is on.
 */
#include "fmi2Functions.h"
#include "instance.h"

#define ALL_MODES (MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP | MODE_TERMINATED | MODE_ERROR)

static void fmi2_log(void *p, int level, const char *category, const char *message) {
    Instance *inst = (Instance *)p;
    const fmi2CallbackFunctions *cb = (const fmi2CallbackFunctions *)inst->env;
    if (!cb || !cb->logger) return;
    fmi2Status status = level == 2 ? fmi2Error : (level == 1 ? fmi2Warning : fmi2OK);
    cb->logger(cb->componentEnvironment, inst->name, status, category, message);
}

static fmi2Status fail(Instance *inst) {
    (void)inst;
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    for (size_t i = 0; i < nCategories; i++) {
        const char *cat = categories[i];
        if (!cat || (strcmp(cat, "logEvents") && strcmp(cat, "logStatusWarning") && strcmp(cat, "logStatusError"))) {
            instance_logf(inst, 2, "logStatusError", "fmi2SetDebugLogging: unknown log category %s",
                          cat ? cat : "(null)");
            return fmi2Error;
        }
    }
    inst->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->logger) return NULL;
    const char *name = instanceName ? instanceName : "";
    if (fmuType != fmi2CoSimulation) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          "fmi2Instantiate: this FMU supports Co-Simulation only");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, INSTANTIATION_TOKEN) != 0) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          "fmi2Instantiate: GUID does not match this binary (mixed-up modelDescription?)");
        return NULL;
    }
    Instance *inst = (Instance *)calloc(1, sizeof(Instance));
    if (!inst) return NULL;
    inst->name = (char *)malloc(strlen(name) + 1);
    if (!inst->name) { free(inst); return NULL; }
    strcpy(inst->name, name);
    inst->env = (void *)functions;
    inst->log = fmi2_log;
    inst->logging_on = loggingOn ? 1 : 0;
    inst->mode = MODE_INSTANTIATED;
    instance_set_start_values(inst);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return;
    free(inst->name);
    free(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *inst = (Instance *)c;
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (!instance_allowed(inst, "fmi2SetupExperiment", MODE_INSTANTIATED)) return fail(inst);
    inst->data.time = startTime;
    inst->data.v[0] = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!instance_allowed(inst, "fmi2EnterInitializationMode", MODE_INSTANTIATED)) return fail(inst);
    inst->mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!instance_allowed(inst, "fmi2ExitInitializationMode", MODE_INITIALIZATION)) return fail(inst);
    if (!instance_initialize(inst)) { inst->mode = MODE_ERROR; return fmi2Error; }
    inst->mode = MODE_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!instance_allowed(inst, "fmi2Terminate", MODE_STEP | MODE_ERROR)) return fail(inst);
    inst->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!instance_allowed(inst, "fmi2Reset", ALL_MODES)) return fail(inst);
    inst->mode = MODE_INSTANTIATED;
    instance_set_start_values(inst);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    if (!instance_allowed(inst, "fmi2GetReal", MODE_INITIALIZATION | MODE_STEP | MODE_TERMINATED | MODE_ERROR))
        return fail(inst);
    if (nvr > 0 && (!vr || !value)) return fmi2Error;
    if (inst->mode == MODE_INITIALIZATION && !instance_initialize(inst)) return fmi2Error;
    for (size_t i = 0; i < nvr; i++)
        if (!instance_get_real(inst, vr[i], &value[i])) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    if (!instance_allowed(inst, "fmi2SetReal", MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP))
        return fail(inst);
    if (nvr > 0 && (!vr || !value)) return fmi2Error;
    for (size_t i = 0; i < nvr; i++)
        if (!instance_set_real(inst, vr[i], value[i])) return fmi2Error;
    return fmi2OK;
}

static fmi2Status no_such_type(fmi2Component c, const char *fn, size_t nvr) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    instance_logf(inst, 2, "logStatusError", "%s: this FMU has no variables of that type", fn);
    return fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    (void)vr; (void)value;
    return no_such_type(c, "fmi2GetInteger", nvr);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    (void)vr; (void)value;
    return no_such_type(c, "fmi2GetBoolean", nvr);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr; (void)value;
    return no_such_type(c, "fmi2GetString", nvr);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    (void)vr; (void)value;
    return no_such_type(c, "fmi2SetInteger", nvr);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    (void)vr; (void)value;
    return no_such_type(c, "fmi2SetBoolean", nvr);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)vr; (void)value;
    return no_such_type(c, "fmi2SetString", nvr);
}

/* ---- FMU state: a copy of the model data and mode ---- */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *inst = (Instance *)c;
    if (!instance_allowed(inst, "fmi2GetFMUstate", MODE_INITIALIZATION | MODE_STEP | MODE_TERMINATED | MODE_INSTANTIATED))
        return fail(inst);
    return instance_save_state(inst, FMUstate) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    Instance *inst = (Instance *)c;
    if (!instance_allowed(inst, "fmi2SetFMUstate", ALL_MODES)) return fail(inst);
    return instance_restore_state(inst, "fmi2SetFMUstate", FMUstate) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)c;
    instance_free_state(FMUstate);
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)c; (void)FMUstate;
    if (!size) return fmi2Error;
    *size = sizeof(SavedState);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    return instance_serialize_state(inst, "fmi2SerializeFMUstate", FMUstate, serializedState, size) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    return instance_deserialize_state(inst, "fmi2DeSerializeFMUstate", serializedState, size, FMUstate)
               ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    Instance *inst = (Instance *)c;
    if (inst) instance_logf(inst, 2, "logStatusError", "fmi2GetDirectionalDerivative is not supported");
    return fmi2Error;
}

/* ---- Co-Simulation ---- */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    instance_logf(inst, 2, "logStatusError", "fmi2SetRealInputDerivatives is not supported (canInterpolateInputs=false)");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    instance_logf(inst, 2, "logStatusError", "fmi2GetRealOutputDerivatives is not supported (maxOutputDerivativeOrder=0)");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *inst = (Instance *)c;
    if (!instance_allowed(inst, "fmi2DoStep", MODE_STEP)) return fail(inst);
    int s = instance_do_step(inst, currentCommunicationPoint, communicationStepSize);
    return s == 0 ? fmi2OK : (s == 1 ? fmi2Warning : fmi2Error);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (inst) instance_logf(inst, 2, "logStatusError", "fmi2CancelStep: steps are synchronous, nothing to cancel");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;  /* steps are synchronous: no pending status to query */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *inst = (Instance *)c;
    if (!inst || !value) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) { *value = inst->data.time; return fmi2OK; }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *inst = (Instance *)c;
    if (!inst || !value) return fmi2Error;
    if (s == fmi2Terminated) { *value = fmi2False; return fmi2OK; }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}
