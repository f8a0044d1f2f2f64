/* FMI 2.0 API of a blocks FMU (plain C99, one translation unit): co-simulation, model
   exchange or both, as config.h says. The work is done by fmu_core.h (and fmu_me.h); this
   file maps FMI 2 calls onto it. */
#include "fmi2Functions.h"
#include "fmu_core.h"

typedef struct {
    Core core; /* first member: a Core* is an Instance* */
    fmi2CallbackFunctions cb;
} Instance;

/* the snapshot an fmi2FMUstate points to */
typedef struct { Snapshot s; } SavedState;

static void fmi2_sink(Core *core, int status, const char *category, const char *message) {
    Instance *inst = (Instance *)core;
    char safe[1024];
    size_t i, j = 0;
    if (inst->cb.logger == NULL) return;
    /* the logger formats its message like printf: escape every '%' */
    for (i = 0; message[i] != '\0' && j + 2 < sizeof safe; i++) {
        safe[j++] = message[i];
        if (message[i] == '%') safe[j++] = '%';
    }
    safe[j] = '\0';
    inst->cb.logger(inst->cb.componentEnvironment, core->name, (fmi2Status)status, category, safe);
}

static Instance *as_instance(fmi2Component c) { return (Instance *)c; }

#define BEGIN(function, states)                                         \
    Instance *inst = as_instance(c);                                    \
    if (inst == NULL) return fmi2Error;                                 \
    if (!core_allowed(&inst->core, function, states)) return fmi2Error;

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    BEGIN("fmi2SetDebugLogging", M_ANY)
    return (fmi2Status)core_set_debug_logging(&inst->core, loggingOn, nCategories, categories);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    Instance *inst;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL) return NULL;
    if (functions->allocateMemory != NULL)
        inst = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    else
        inst = (Instance *)calloc(1, sizeof(Instance));
    if (inst == NULL) return NULL;
    inst->cb = *functions;
    core_init(&inst->core, instanceName, loggingOn, fmi2_sink);
    if (instanceName == NULL || instanceName[0] == '\0') {
        core_log(&inst->core, S_ERROR, "fmi2Instantiate: the instance name is empty");
        fmi2FreeInstance(inst);
        return NULL;
    }
    if ((fmuType == fmi2CoSimulation && !HAS_CO_SIMULATION) ||
        (fmuType == fmi2ModelExchange && !HAS_MODEL_EXCHANGE) ||
        (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange)) {
        core_log(&inst->core, S_ERROR, "fmi2Instantiate: " MODEL_NAME " is %s FMU only",
                 HAS_CO_SIMULATION ? "a co-simulation" : "a model-exchange");
        fmi2FreeInstance(inst);
        return NULL;
    }
    inst->core.model_exchange = fmuType == fmi2ModelExchange;
    if (fmuGUID == NULL || strcmp(fmuGUID, INSTANTIATION_TOKEN) != 0) {
        core_log(&inst->core, S_ERROR, "fmi2Instantiate: GUID '%s' is not this FMU's " INSTANTIATION_TOKEN,
                 fmuGUID ? fmuGUID : "(null)");
        fmi2FreeInstance(inst);
        return NULL;
    }
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = as_instance(c);
    if (inst == NULL) return;
    if (inst->cb.freeMemory != NULL)
        inst->cb.freeMemory(inst);
    else
        free(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    BEGIN("fmi2SetupExperiment", M_INSTANTIATED)
    (void)toleranceDefined;
    (void)tolerance;
    if (!isfinite(startTime))
        return (fmi2Status)core_fail(&inst->core, "fmi2SetupExperiment: start time %g is not finite", startTime);
    if (stopTimeDefined && !(stopTime >= startTime))
        return (fmi2Status)core_fail(&inst->core, "fmi2SetupExperiment: stop time %g is before the start time %g",
                                     stopTime, startTime);
    inst->core.start_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = as_instance(c);
    if (inst == NULL) return fmi2Error;
    return (fmi2Status)core_enter_initialization(&inst->core, "fmi2EnterInitializationMode",
                                                 inst->core.start_time);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = as_instance(c);
    if (inst == NULL) return fmi2Error;
    return (fmi2Status)core_exit_initialization(&inst->core, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *inst = as_instance(c);
    if (inst == NULL) return fmi2Error;
    return (fmi2Status)core_terminate(&inst->core, "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = as_instance(c);
    if (inst == NULL) return fmi2Error;
    return (fmi2Status)core_reset(&inst->core, "fmi2Reset");
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *inst = as_instance(c);
    if (inst == NULL) return fmi2Error;
    return (fmi2Status)core_get(&inst->core, "fmi2GetReal", TYPE_FLOAT64, vr, nvr, value, nvr);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance *inst = as_instance(c);
    if (inst == NULL) return fmi2Error;
    return (fmi2Status)core_get(&inst->core, "fmi2GetInteger", TYPE_INT32, vr, nvr, value, nvr);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    BEGIN("fmi2GetBoolean", GET_STATES)
    (void)value;
    return (fmi2Status)core_no_variables(&inst->core, "fmi2GetBoolean", vr, nvr);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    BEGIN("fmi2GetString", GET_STATES)
    (void)value;
    return (fmi2Status)core_no_variables(&inst->core, "fmi2GetString", vr, nvr);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *inst = as_instance(c);
    if (inst == NULL) return fmi2Error;
    return (fmi2Status)core_set(&inst->core, "fmi2SetReal", TYPE_FLOAT64, vr, nvr, value, nvr);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    Instance *inst = as_instance(c);
    if (inst == NULL) return fmi2Error;
    return (fmi2Status)core_set(&inst->core, "fmi2SetInteger", TYPE_INT32, vr, nvr, value, nvr);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    BEGIN("fmi2SetBoolean", M_INSTANTIATED | M_INITIALIZATION | M_STEP)
    (void)value;
    return (fmi2Status)core_no_variables(&inst->core, "fmi2SetBoolean", vr, nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    BEGIN("fmi2SetString", M_INSTANTIATED | M_INITIALIZATION | M_STEP)
    (void)value;
    return (fmi2Status)core_no_variables(&inst->core, "fmi2SetString", vr, nvr);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    SavedState *saved;
    BEGIN("fmi2GetFMUstate", M_ANY)
    if (FMUstate == NULL) return (fmi2Status)core_fail(&inst->core, "fmi2GetFMUstate: FMUstate is NULL");
    saved = (SavedState *)*FMUstate;
    if (saved == NULL) {
        saved = inst->cb.allocateMemory ? (SavedState *)inst->cb.allocateMemory(1, sizeof *saved)
                                        : (SavedState *)calloc(1, sizeof *saved);
        if (saved == NULL) return (fmi2Status)core_fail(&inst->core, "fmi2GetFMUstate: out of memory");
    }
    saved->s = inst->core.s;
    *FMUstate = saved;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    BEGIN("fmi2SetFMUstate", M_ANY)
    if (FMUstate == NULL) return (fmi2Status)core_fail(&inst->core, "fmi2SetFMUstate: FMUstate is NULL");
    inst->core.s = ((SavedState *)FMUstate)->s;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2FreeFMUstate", M_ANY)
    if (FMUstate == NULL || *FMUstate == NULL) return fmi2OK;
    if (inst->cb.freeMemory) inst->cb.freeMemory(*FMUstate); else free(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    BEGIN("fmi2SerializedFMUstateSize", M_ANY)
    (void)FMUstate;
    if (size == NULL) return (fmi2Status)core_fail(&inst->core, "fmi2SerializedFMUstateSize: size is NULL");
    *size = core_serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    BEGIN("fmi2SerializeFMUstate", M_ANY)
    if (FMUstate == NULL || serializedState == NULL || size < core_serialized_size())
        return (fmi2Status)core_fail(&inst->core, "fmi2SerializeFMUstate: needs a state and %u bytes",
                                     (unsigned int)core_serialized_size());
    core_serialize(&((SavedState *)FMUstate)->s, (unsigned char *)serializedState);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    Snapshot s;
    SavedState *saved;
    BEGIN("fmi2DeSerializeFMUstate", M_ANY)
    if (FMUstate == NULL) return (fmi2Status)core_fail(&inst->core, "fmi2DeSerializeFMUstate: FMUstate is NULL");
    if (core_deserialize(&inst->core, "fmi2DeSerializeFMUstate", (const unsigned char *)serializedState,
                         size, &s) != S_OK)
        return fmi2Error;
    saved = (SavedState *)*FMUstate;
    if (saved == NULL) {
        saved = inst->cb.allocateMemory ? (SavedState *)inst->cb.allocateMemory(1, sizeof *saved)
                                        : (SavedState *)calloc(1, sizeof *saved);
        if (saved == NULL) return (fmi2Status)core_fail(&inst->core, "fmi2DeSerializeFMUstate: out of memory");
    }
    saved->s = s;
    *FMUstate = saved;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    BEGIN("fmi2GetDirectionalDerivative", M_ANY)
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return (fmi2Status)core_fail(&inst->core, "fmi2GetDirectionalDerivative: not provided "
                                 "(providesDirectionalDerivative = false)");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    BEGIN("fmi2SetRealInputDerivatives", M_ANY)
    (void)vr; (void)nvr; (void)order; (void)value;
    return (fmi2Status)core_fail(&inst->core, "fmi2SetRealInputDerivatives: not supported "
                                 "(canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    BEGIN("fmi2GetRealOutputDerivatives", M_ANY)
    (void)vr; (void)nvr; (void)order; (void)value;
    return (fmi2Status)core_fail(&inst->core, "fmi2GetRealOutputDerivatives: not supported "
                                 "(maxOutputDerivativeOrder = 0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *inst = as_instance(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (inst == NULL) return fmi2Error;
    return (fmi2Status)core_do_step(&inst->core, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    BEGIN("fmi2CancelStep", M_ANY)
    return (fmi2Status)core_fail(&inst->core, "fmi2CancelStep: doStep never runs asynchronously");
}

#define STATUS_STATES (M_STEP | M_STEP_DISCARDED | M_TERMINATED)

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    BEGIN("fmi2GetStatus", STATUS_STATES)
    if (value == NULL) return (fmi2Status)core_fail(&inst->core, "fmi2GetStatus: value is NULL");
    if (s != fmi2DoStepStatus)
        return (fmi2Status)core_fail(&inst->core, "fmi2GetStatus: status kind %d is not a fmi2Status", (int)s);
    *value = inst->core.s.machine == M_STEP_DISCARDED ? fmi2Discard : fmi2OK;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    BEGIN("fmi2GetRealStatus", STATUS_STATES)
    if (value == NULL) return (fmi2Status)core_fail(&inst->core, "fmi2GetRealStatus: value is NULL");
    if (s != fmi2LastSuccessfulTime)
        return (fmi2Status)core_fail(&inst->core, "fmi2GetRealStatus: only fmi2LastSuccessfulTime is a Real status");
    *value = inst->core.s.last_successful_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    BEGIN("fmi2GetIntegerStatus", STATUS_STATES)
    (void)s; (void)value;
    return (fmi2Status)core_fail(&inst->core, "fmi2GetIntegerStatus: there is no Integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    BEGIN("fmi2GetBooleanStatus", STATUS_STATES)
    if (value == NULL) return (fmi2Status)core_fail(&inst->core, "fmi2GetBooleanStatus: value is NULL");
    if (s != fmi2Terminated)
        return (fmi2Status)core_fail(&inst->core, "fmi2GetBooleanStatus: only fmi2Terminated is a Boolean status");
    *value = inst->core.s.model_terminated ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    BEGIN("fmi2GetStringStatus", STATUS_STATES)
    if (value == NULL) return (fmi2Status)core_fail(&inst->core, "fmi2GetStringStatus: value is NULL");
    if (s != fmi2PendingStatus)
        return (fmi2Status)core_fail(&inst->core, "fmi2GetStringStatus: only fmi2PendingStatus is a String status");
    *value = "";
    return fmi2OK;
}

#if HAS_MODEL_EXCHANGE
/* --- model exchange (fmu_me.h) ------------------------------------------------------------ */
fmi2Status fmi2EnterEventMode(fmi2Component c) {
    Instance *inst = as_instance(c);
    if (inst == NULL) return fmi2Error;
    return (fmi2Status)core_enter_event_mode(&inst->core, "fmi2EnterEventMode");
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    EventUpdate e;
    int status;
    BEGIN("fmi2NewDiscreteStates", M_EVENT)
    if (info == NULL) return (fmi2Status)core_fail(&inst->core, "fmi2NewDiscreteStates: eventInfo is NULL");
    status = core_update_discrete_states(&inst->core, "fmi2NewDiscreteStates", &e);
    if (status != S_OK) return (fmi2Status)status;
    info->newDiscreteStatesNeeded = e.discrete_states_need_update ? fmi2True : fmi2False;
    info->terminateSimulation = e.terminate ? fmi2True : fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = e.values_changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = e.next_time_defined ? fmi2True : fmi2False;
    info->nextEventTime = e.next_time_defined ? e.next_time : 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    Instance *inst = as_instance(c);
    if (inst == NULL) return fmi2Error;
    return (fmi2Status)core_enter_continuous_mode(&inst->core, "fmi2EnterContinuousTimeMode");
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    int enter = 0, terminate = 0, status;
    Instance *inst = as_instance(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (inst == NULL) return fmi2Error;
    if (enterEventMode == NULL || terminateSimulation == NULL)
        return (fmi2Status)core_fail(&inst->core, "fmi2CompletedIntegratorStep: an output argument is NULL");
    status = core_completed_integrator_step(&inst->core, "fmi2CompletedIntegratorStep", &enter, &terminate);
    *enterEventMode = enter ? fmi2True : fmi2False;
    *terminateSimulation = terminate ? fmi2True : fmi2False;
    return (fmi2Status)status;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    Instance *inst = as_instance(c);
    if (inst == NULL) return fmi2Error;
    return (fmi2Status)core_set_time(&inst->core, "fmi2SetTime", time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Instance *inst = as_instance(c);
    if (inst == NULL) return fmi2Error;
    return (fmi2Status)core_set_continuous_states(&inst->core, "fmi2SetContinuousStates", x, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    Instance *inst = as_instance(c);
    if (inst == NULL) return fmi2Error;
    return (fmi2Status)core_get_slots(&inst->core, "fmi2GetDerivatives", DERIVATIVE_SLOTS, N_STATES,
                                      derivatives, nx, "derivatives");
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    Instance *inst = as_instance(c);
    if (inst == NULL) return fmi2Error;
    return (fmi2Status)core_get_slots(&inst->core, "fmi2GetEventIndicators", INDICATOR_SLOTS,
                                      N_EVENT_INDICATORS, eventIndicators, ni, "event indicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Instance *inst = as_instance(c);
    if (inst == NULL) return fmi2Error;
    return (fmi2Status)core_get_slots(&inst->core, "fmi2GetContinuousStates", STATE_SLOTS, N_STATES,
                                      x, nx, "continuous states");
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    Instance *inst = as_instance(c);
    if (inst == NULL) return fmi2Error;
    return (fmi2Status)core_get_nominals(&inst->core, "fmi2GetNominalsOfContinuousStates", x_nominal, nx);
}
#endif
