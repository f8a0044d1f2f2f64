/* FMI 3.0 API of a blocks FMU (plain C99, one translation unit): co-simulation, model
   exchange or both, as config.h says. The work is done by fmu_core.h (and fmu_me.h); this
   file maps FMI 3 calls onto it. Functions of the interface types the FMU does not have
   (scheduled execution, clocks; model exchange or co-simulation) exist, as the standard asks,
   and return fmi3Error saying they are not supported. */
#include "fmi3Functions.h"
#include "fmu_core.h"

typedef struct {
    Core core; /* first member: a Core* is an Instance* */
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
} Instance;

typedef struct { Snapshot s; } SavedState;

static void fmi3_sink(Core *core, int status, const char *category, const char *message) {
    Instance *inst = (Instance *)core;
    if (inst->log_message != NULL)
        inst->log_message(inst->environment, (fmi3Status)status, category, message);
}

#define INST ((Instance *)instance)
#define CHECK(function, states)                                           \
    if (instance == NULL) return fmi3Error;                               \
    if (!core_allowed(&INST->core, function, states)) return fmi3Error;
#define FAIL(...) ((fmi3Status)core_fail(&INST->core, __VA_ARGS__))

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    CHECK("fmi3SetDebugLogging", M_ANY)
    return (fmi3Status)core_set_debug_logging(&INST->core, loggingOn, nCategories, categories);
}

/* A new instance, or NULL after logging why not (an empty name, a wrong token). */
static Instance *new_instance(const char *function, fmi3String instanceName,
                              fmi3String instantiationToken, fmi3Boolean loggingOn,
                              fmi3InstanceEnvironment instanceEnvironment,
                              fmi3LogMessageCallback logMessage) {
    Instance *inst = (Instance *)calloc(1, sizeof(Instance));
    if (inst == NULL) return NULL;
    inst->environment = instanceEnvironment;
    inst->log_message = logMessage;
    core_init(&inst->core, instanceName, loggingOn, fmi3_sink);
    if (instanceName == NULL || instanceName[0] == '\0') {
        core_log(&inst->core, S_ERROR, "%s: the instance name is empty", function);
    } else if (instantiationToken == NULL || strcmp(instantiationToken, INSTANTIATION_TOKEN) != 0) {
        core_log(&inst->core, S_ERROR, "%s: token '%s' is not this FMU's " INSTANTIATION_TOKEN,
                 function, instantiationToken ? instantiationToken : "(null)");
    } else {
        return inst;
    }
    free(inst);
    return NULL;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
#if HAS_MODEL_EXCHANGE
    Instance *inst;
    (void)resourcePath; (void)visible;
    inst = new_instance("fmi3InstantiateModelExchange", instanceName, instantiationToken, loggingOn,
                        instanceEnvironment, logMessage);
    if (inst != NULL) inst->core.model_exchange = 1;
    return inst;
#else
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   MODEL_NAME " is a co-simulation FMU only: no model exchange");
    (void)instanceName;
    return NULL;
#endif
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    Instance *inst;
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables; (void)intermediateUpdate;
    if (!HAS_CO_SIMULATION) {
        if (logMessage)
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       MODEL_NAME " is a model-exchange FMU only: no co-simulation");
        return NULL;
    }
    inst = new_instance("fmi3InstantiateCoSimulation", instanceName, instantiationToken, loggingOn,
                        instanceEnvironment, logMessage);
    if (inst == NULL) return NULL;
    if (eventModeUsed) {
        core_log(&inst->core, S_ERROR, "fmi3InstantiateCoSimulation: this FMU has no event mode "
                 "(hasEventMode = false)");
    } else if (nRequiredIntermediateVariables > 0) {
        core_log(&inst->core, S_ERROR, "fmi3InstantiateCoSimulation: this FMU has no intermediate "
                 "variables");
    } else {
        return inst;
    }
    free(inst);
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn; (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   MODEL_NAME " is a co-simulation FMU only: no scheduled execution");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined; (void)tolerance;
    CHECK("fmi3EnterInitializationMode", M_INSTANTIATED)
    if (stopTimeDefined && !(stopTime >= startTime))
        return FAIL("fmi3EnterInitializationMode: stop time %g is before the start time %g",
                    stopTime, startTime);
    return (fmi3Status)core_enter_initialization(&INST->core, "fmi3EnterInitializationMode", startTime);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    if (instance == NULL) return fmi3Error;
    return (fmi3Status)core_exit_initialization(&INST->core, "fmi3ExitInitializationMode");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    if (instance == NULL) return fmi3Error;
    return (fmi3Status)core_terminate(&INST->core, "fmi3Terminate");
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    if (instance == NULL) return fmi3Error;
    return (fmi3Status)core_reset(&INST->core, "fmi3Reset");
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    if (instance == NULL) return fmi3Error;
    return (fmi3Status)core_get(&INST->core, "fmi3GetFloat64", TYPE_FLOAT64, valueReferences,
                                      nValueReferences, values, nValues);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    if (instance == NULL) return fmi3Error;
    return (fmi3Status)core_set(&INST->core, "fmi3SetFloat64", TYPE_FLOAT64, valueReferences,
                                      nValueReferences, values, nValues);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int32 values[], size_t nValues) {
    if (instance == NULL) return fmi3Error;
    return (fmi3Status)core_get(&INST->core, "fmi3GetInt32", TYPE_INT32, valueReferences,
                                    nValueReferences, (int *)values, nValues);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int32 values[], size_t nValues) {
    if (instance == NULL) return fmi3Error;
    return (fmi3Status)core_set(&INST->core, "fmi3SetInt32", TYPE_INT32, valueReferences,
                                    nValueReferences, (const int *)values, nValues);
}

/* Types this FMU has no variables of: a call naming a variable is an error. */
#define NO_GETTER(Name, T)                                                                   \
    fmi3Status fmi3Get##Name(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, T values[], size_t nValues) {          \
        (void)values; (void)nValues;                                                         \
        CHECK("fmi3Get" #Name, GET_STATES)                                                   \
        return (fmi3Status)core_no_variables(&INST->core, "fmi3Get" #Name, valueReferences,    \
                                             nValueReferences);                              \
    }
#define NO_SETTER(Name, T)                                                                   \
    fmi3Status fmi3Set##Name(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                             size_t nValueReferences, const T values[], size_t nValues) {    \
        (void)values; (void)nValues;                                                         \
        CHECK("fmi3Set" #Name, M_INSTANTIATED | M_INITIALIZATION | M_STEP)                   \
        return (fmi3Status)core_no_variables(&INST->core, "fmi3Set" #Name, valueReferences,    \
                                             nValueReferences);                              \
    }
NO_GETTER(Float32, fmi3Float32)
NO_GETTER(Int8, fmi3Int8)
NO_GETTER(UInt8, fmi3UInt8)
NO_GETTER(Int16, fmi3Int16)
NO_GETTER(UInt16, fmi3UInt16)
NO_GETTER(UInt32, fmi3UInt32)
NO_GETTER(Int64, fmi3Int64)
NO_GETTER(UInt64, fmi3UInt64)
NO_GETTER(Boolean, fmi3Boolean)
NO_GETTER(String, fmi3String)
NO_SETTER(Float32, fmi3Float32)
NO_SETTER(Int8, fmi3Int8)
NO_SETTER(UInt8, fmi3UInt8)
NO_SETTER(Int16, fmi3Int16)
NO_SETTER(UInt16, fmi3UInt16)
NO_SETTER(UInt32, fmi3UInt32)
NO_SETTER(Int64, fmi3Int64)
NO_SETTER(UInt64, fmi3UInt64)
NO_SETTER(Boolean, fmi3Boolean)
NO_SETTER(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues) {
    (void)valueSizes; (void)values; (void)nValues;
    CHECK("fmi3GetBinary", GET_STATES)
    return (fmi3Status)core_no_variables(&INST->core, "fmi3GetBinary", valueReferences, nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)valueSizes; (void)values; (void)nValues;
    CHECK("fmi3SetBinary", M_INSTANTIATED | M_INITIALIZATION | M_STEP)
    return (fmi3Status)core_no_variables(&INST->core, "fmi3SetBinary", valueReferences, nValueReferences);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[]) {
    (void)valueReferences; (void)nValueReferences; (void)values;
    CHECK("fmi3GetClock", M_ANY)
    return FAIL("fmi3GetClock: this FMU has no clocks");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[]) {
    (void)valueReferences; (void)nValueReferences; (void)values;
    CHECK("fmi3SetClock", M_ANY)
    return FAIL("fmi3SetClock: this FMU has no clocks");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference; (void)nDependencies;
    CHECK("fmi3GetNumberOfVariableDependencies", M_ANY)
    return FAIL("fmi3GetNumberOfVariableDependencies: not provided; see ModelStructure");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
    CHECK("fmi3GetVariableDependencies", M_ANY)
    return FAIL("fmi3GetVariableDependencies: not provided; see ModelStructure");
}

static SavedState *new_saved(void) { return (SavedState *)calloc(1, sizeof(SavedState)); }

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    SavedState *saved;
    CHECK("fmi3GetFMUState", M_ANY)
    if (FMUState == NULL) return FAIL("fmi3GetFMUState: FMUState is NULL");
    saved = *FMUState ? (SavedState *)*FMUState : new_saved();
    if (saved == NULL) return FAIL("fmi3GetFMUState: out of memory");
    saved->s = INST->core.s;
    *FMUState = saved;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    CHECK("fmi3SetFMUState", M_ANY)
    if (FMUState == NULL) return FAIL("fmi3SetFMUState: FMUState is NULL");
    INST->core.s = ((SavedState *)FMUState)->s;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    CHECK("fmi3FreeFMUState", M_ANY)
    if (FMUState == NULL) return fmi3OK;
    free(*FMUState);
    *FMUState = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    (void)FMUState;
    CHECK("fmi3SerializedFMUStateSize", M_ANY)
    if (size == NULL) return FAIL("fmi3SerializedFMUStateSize: size is NULL");
    *size = core_serialized_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    CHECK("fmi3SerializeFMUState", M_ANY)
    if (FMUState == NULL || serializedState == NULL || size < core_serialized_size())
        return FAIL("fmi3SerializeFMUState: needs a state and %u bytes", (unsigned int)core_serialized_size());
    core_serialize(&((SavedState *)FMUState)->s, (unsigned char *)serializedState);
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    Snapshot s;
    SavedState *saved;
    CHECK("fmi3DeserializeFMUState", M_ANY)
    if (FMUState == NULL) return FAIL("fmi3DeserializeFMUState: FMUState is NULL");
    if (core_deserialize(&INST->core, "fmi3DeserializeFMUState", (const unsigned char *)serializedState,
                         size, &s) != S_OK)
        return fmi3Error;
    saved = *FMUState ? (SavedState *)*FMUState : new_saved();
    if (saved == NULL) return FAIL("fmi3DeserializeFMUState: out of memory");
    saved->s = s;
    *FMUState = saved;
    return fmi3OK;
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                        size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    CHECK("fmi3GetDirectionalDerivative", M_ANY)
    return FAIL("fmi3GetDirectionalDerivative: not provided (providesDirectionalDerivatives = false)");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                    const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                    size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    CHECK("fmi3GetAdjointDerivative", M_ANY)
    return FAIL("fmi3GetAdjointDerivative: not provided (providesAdjointDerivatives = false)");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    CHECK("fmi3EnterConfigurationMode", M_ANY)
    return FAIL("fmi3EnterConfigurationMode: this FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    CHECK("fmi3ExitConfigurationMode", M_ANY)
    return FAIL("fmi3ExitConfigurationMode: this FMU has no structural parameters");
}

#define NO_CLOCKS(function)                               \
    CHECK(function, M_ANY)                                \
    return FAIL(function ": this FMU has no clocks");

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    NO_CLOCKS("fmi3GetIntervalDecimal")
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions; (void)qualifiers;
    NO_CLOCKS("fmi3GetIntervalFraction")
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    NO_CLOCKS("fmi3GetShiftDecimal")
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    NO_CLOCKS("fmi3GetShiftFraction")
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    NO_CLOCKS("fmi3SetIntervalDecimal")
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    NO_CLOCKS("fmi3SetIntervalFraction")
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    NO_CLOCKS("fmi3SetShiftDecimal")
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    NO_CLOCKS("fmi3SetShiftFraction")
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    CHECK("fmi3EvaluateDiscreteStates", M_ANY)
    return FAIL("fmi3EvaluateDiscreteStates: this FMU has no event mode");
}

#if HAS_MODEL_EXCHANGE
/* --- model exchange (fmu_me.h) ------------------------------------------------------------ */
fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    if (instance == NULL) return fmi3Error;
    return (fmi3Status)core_enter_event_mode(&INST->core, "fmi3EnterEventMode");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime) {
    EventUpdate e;
    int status;
    CHECK("fmi3UpdateDiscreteStates", M_EVENT)
    if (discreteStatesNeedUpdate == NULL || terminateSimulation == NULL ||
        nominalsOfContinuousStatesChanged == NULL || valuesOfContinuousStatesChanged == NULL ||
        nextEventTimeDefined == NULL || nextEventTime == NULL)
        return FAIL("fmi3UpdateDiscreteStates: an output argument is NULL");
    status = core_update_discrete_states(&INST->core, "fmi3UpdateDiscreteStates", &e);
    if (status != S_OK) return (fmi3Status)status;
    *discreteStatesNeedUpdate = e.discrete_states_need_update ? fmi3True : fmi3False;
    *terminateSimulation = e.terminate ? fmi3True : fmi3False;
    *nominalsOfContinuousStatesChanged = fmi3False;
    *valuesOfContinuousStatesChanged = e.values_changed ? fmi3True : fmi3False;
    *nextEventTimeDefined = e.next_time_defined ? fmi3True : fmi3False;
    *nextEventTime = e.next_time_defined ? e.next_time : 0.0;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    if (instance == NULL) return fmi3Error;
    return (fmi3Status)core_enter_continuous_mode(&INST->core, "fmi3EnterContinuousTimeMode");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    int enter = 0, terminate = 0, status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (instance == NULL) return fmi3Error;
    if (enterEventMode == NULL || terminateSimulation == NULL)
        return FAIL("fmi3CompletedIntegratorStep: an output argument is NULL");
    status = core_completed_integrator_step(&INST->core, "fmi3CompletedIntegratorStep", &enter, &terminate);
    *enterEventMode = enter ? fmi3True : fmi3False;
    *terminateSimulation = terminate ? fmi3True : fmi3False;
    return (fmi3Status)status;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    if (instance == NULL) return fmi3Error;
    return (fmi3Status)core_set_time(&INST->core, "fmi3SetTime", time);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    if (instance == NULL) return fmi3Error;
    return (fmi3Status)core_set_continuous_states(&INST->core, "fmi3SetContinuousStates",
                                                  continuousStates, nContinuousStates);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    if (instance == NULL) return fmi3Error;
    return (fmi3Status)core_get_slots(&INST->core, "fmi3GetContinuousStateDerivatives", DERIVATIVE_SLOTS,
                                      N_STATES, derivatives, nContinuousStates, "derivatives");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators) {
    if (instance == NULL) return fmi3Error;
    return (fmi3Status)core_get_slots(&INST->core, "fmi3GetEventIndicators", INDICATOR_SLOTS,
                                      N_EVENT_INDICATORS, eventIndicators, nEventIndicators,
                                      "event indicators");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    if (instance == NULL) return fmi3Error;
    return (fmi3Status)core_get_slots(&INST->core, "fmi3GetContinuousStates", STATE_SLOTS, N_STATES,
                                      continuousStates, nContinuousStates, "continuous states");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    if (instance == NULL) return fmi3Error;
    return (fmi3Status)core_get_nominals(&INST->core, "fmi3GetNominalsOfContinuousStates", nominals,
                                         nContinuousStates);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    CHECK("fmi3GetNumberOfEventIndicators", M_ANY)
    if (nEventIndicators == NULL) return FAIL("fmi3GetNumberOfEventIndicators: the argument is NULL");
    *nEventIndicators = N_EVENT_INDICATORS;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    CHECK("fmi3GetNumberOfContinuousStates", M_ANY)
    if (nContinuousStates == NULL) return FAIL("fmi3GetNumberOfContinuousStates: the argument is NULL");
    *nContinuousStates = N_STATES;
    return fmi3OK;
}

#else
fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    CHECK("fmi3EnterEventMode", M_ANY)
    return FAIL("fmi3EnterEventMode: this FMU has no event mode");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    CHECK("fmi3UpdateDiscreteStates", M_ANY)
    return FAIL("fmi3UpdateDiscreteStates: this FMU has no event mode");
}

#define NO_MODEL_EXCHANGE(function)                                    \
    CHECK(function, M_ANY)                                             \
    return FAIL(function ": this is a co-simulation FMU only");

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    NO_MODEL_EXCHANGE("fmi3EnterContinuousTimeMode")
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    NO_MODEL_EXCHANGE("fmi3CompletedIntegratorStep")
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    NO_MODEL_EXCHANGE("fmi3SetTime")
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    NO_MODEL_EXCHANGE("fmi3SetContinuousStates")
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    (void)derivatives; (void)nContinuousStates;
    NO_MODEL_EXCHANGE("fmi3GetContinuousStateDerivatives")
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators) {
    (void)eventIndicators; (void)nEventIndicators;
    NO_MODEL_EXCHANGE("fmi3GetEventIndicators")
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    NO_MODEL_EXCHANGE("fmi3GetContinuousStates")
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    (void)nominals; (void)nContinuousStates;
    NO_MODEL_EXCHANGE("fmi3GetNominalsOfContinuousStates")
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    NO_MODEL_EXCHANGE("fmi3GetNumberOfEventIndicators")
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    NO_MODEL_EXCHANGE("fmi3GetNumberOfContinuousStates")
}

#endif

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    CHECK("fmi3EnterStepMode", M_ANY)
    return FAIL("fmi3EnterStepMode: this FMU has no event mode, so it is in Step Mode after "
                "fmi3ExitInitializationMode");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    CHECK("fmi3GetOutputDerivatives", M_ANY)
    return FAIL("fmi3GetOutputDerivatives: not provided (maxOutputDerivativeOrder = 0)");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    int status;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (instance == NULL) return fmi3Error;
    if (eventHandlingNeeded == NULL || terminateSimulation == NULL || earlyReturn == NULL ||
        lastSuccessfulTime == NULL)
        return FAIL("fmi3DoStep: an output argument is NULL");
    status = core_do_step(&INST->core, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = INST->core.s.model_terminated ? fmi3True : fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = INST->core.s.last_successful_time;
    return INST->core.s.model_terminated ? fmi3OK : (fmi3Status)status;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference; (void)activationTime;
    CHECK("fmi3ActivateModelPartition", M_ANY)
    return FAIL("fmi3ActivateModelPartition: this is a co-simulation FMU only");
}
