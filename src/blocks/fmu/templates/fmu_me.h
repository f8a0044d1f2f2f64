/* The model-exchange half of a blocks FMU, version-independent (fmi2.c and fmi3.c map their
   calls onto it); included by fmu_core.h where config.h says HAS_MODEL_EXCHANGE.

   The continuous states are Float64 variables (outputs with a start value); config.h lists
   their slots in f[] (STATE_SLOTS[N_STATES]), the slots of their derivatives
   (DERIVATIVE_SLOTS[N_STATES]) and of the event indicators (INDICATOR_SLOTS[N_EVENT_INDICATORS]).
   The importer's states are written into the state slots; the model computes the rest.
   model.c defines, besides model_start:
       model_evaluate(ModelState*, double f[], const int n[], double t)
           the outputs, derivatives and event indicators at time t (s) from f[]'s states,
           inputs and parameters
       model_event_update(ModelState*, double f[], int n[], double t, EventUpdate*, char *why,
                          size_t len) -> 0 | nonzero (an error, why says why)
           one event iteration at time t: may change discrete state, f[]'s states (then
           values_changed), ask for a time event or end the simulation
       model_step_completed(ModelState*, const double f[], const int n[], double t) -> 0 | 1
           after an accepted integrator step: 1 asks for an event there (a step event) */
#ifndef BLOCKS_FMU_ME_H
#define BLOCKS_FMU_ME_H

#define ME_STATES (M_INITIALIZATION | M_EVENT | M_CONTINUOUS | M_TERMINATED | M_ERROR)

static int core_count(Core *c, const char *function, size_t given, size_t expected, const char *what) {
    if (given == expected) return S_OK;
    return core_fail(c, "%s: %u %s given, this FMU has %u", function, (unsigned int)given, what,
                     (unsigned int)expected);
}

static int core_enter_event_mode(Core *c, const char *function) {
    if (!core_allowed(c, function, M_EVENT | M_CONTINUOUS)) return S_ERROR;
    c->s.machine = M_EVENT;
    return S_OK;
}

static int core_enter_continuous_mode(Core *c, const char *function) {
    if (!core_allowed(c, function, M_EVENT)) return S_ERROR;
    c->s.machine = M_CONTINUOUS;
    return S_OK;
}

/* One event iteration (fmi2NewDiscreteStates, fmi3UpdateDiscreteStates). */
static int core_update_discrete_states(Core *c, const char *function, EventUpdate *e) {
    char why[400] = "";
    if (!core_allowed(c, function, M_EVENT)) return S_ERROR;
    memset(e, 0, sizeof *e);
    core_evaluate(c, &c->s.model);
    if (model_event_update(&c->s.model, c->s.f, c->s.n, c->s.time, e, why, sizeof why) != 0)
        return core_fail(c, "%s at t = %g s: %s", function, c->s.time, why);
    core_evaluate(c, &c->s.model);
    if (e->next_time_defined && !(isfinite(e->next_time) && e->next_time > c->s.time))
        return core_fail(c, "%s: the model's next time event %g s is not after t = %g s", function,
                         e->next_time, c->s.time);
    if (e->terminate) {
        c->s.model_terminated = 1;
        core_log(c, S_OK, "%s: the model ends the simulation at t = %.17g s: %s", function,
                 c->s.time, why);
    } else if (e->values_changed) {
        core_log(c, S_OK, "%s: event at t = %.17g s changed the continuous states", function,
                 c->s.time);
    }
    return S_OK;
}

static int core_completed_integrator_step(Core *c, const char *function, int *enter_event_mode,
                                          int *terminate) {
    if (!core_allowed(c, function, M_CONTINUOUS)) return S_ERROR;
    if (enter_event_mode == NULL || terminate == NULL)
        return core_fail(c, "%s: an output argument is NULL", function);
    core_evaluate(c, &c->s.model);
    *enter_event_mode = model_step_completed(&c->s.model, c->s.f, c->s.n, c->s.time) != 0;
    *terminate = 0;
    return S_OK;
}

static int core_set_time(Core *c, const char *function, double t) {
    if (!core_allowed(c, function, M_EVENT | M_CONTINUOUS)) return S_ERROR;
    if (!isfinite(t)) return core_fail(c, "%s: time %g is not finite", function, t);
    c->s.time = t;
    return S_OK;
}

/* All or nothing, as core_set: a non-finite state rejects the call (Discard). */
static int core_set_continuous_states(Core *c, const char *function, const double x[], size_t nx) {
    size_t i;
    if (!core_allowed(c, function, M_EVENT | M_CONTINUOUS)) return S_ERROR;
    if (core_count(c, function, nx, N_STATES, "continuous states") != S_OK) return S_ERROR;
    if (nx > 0 && x == NULL) return core_fail(c, "%s: the states are NULL", function);
    for (i = 0; i < nx; i++)
        if (!isfinite(x[i])) {
            core_log(c, S_DISCARD, "%s: rejected state %u = %g: not finite; nothing was set",
                     function, (unsigned int)i + 1, x[i]);
            return S_DISCARD;
        }
    for (i = 0; i < nx; i++) c->s.f[STATE_SLOTS[i]] = x[i];
    return S_OK;
}

/* n values of the f[] slots ``slots`` after evaluating the model (Initialization Mode: at its
   start): the states, their derivatives or the event indicators. */
static int core_get_slots(Core *c, const char *function, const int slots[], size_t expected,
                          double out[], size_t n, const char *what) {
    size_t i;
    if (!core_allowed(c, function, ME_STATES)) return S_ERROR;
    if (core_count(c, function, n, expected, what) != S_OK) return S_ERROR;
    if (n > 0 && out == NULL) return core_fail(c, "%s: the output array is NULL", function);
    core_refresh(c);
    for (i = 0; i < n; i++) out[i] = c->s.f[slots[i]];
    return S_OK;
}

static int core_get_nominals(Core *c, const char *function, double out[], size_t n) {
    size_t i;
    if (!core_allowed(c, function, ME_STATES)) return S_ERROR;
    if (core_count(c, function, n, N_STATES, "continuous states") != S_OK) return S_ERROR;
    if (n > 0 && out == NULL) return core_fail(c, "%s: the output array is NULL", function);
    for (i = 0; i < n; i++) out[i] = 1.0;
    return S_OK;
}

#endif
