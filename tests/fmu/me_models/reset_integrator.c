/* x' = u with a step event: after an integrator step that leaves x above limit, the model
   asks for an event (completedIntegratorStep), whose update resets x to 0 and counts the
   resets (output resets). An input and step events, for the tests. */
typedef struct {
    int resets;
} ModelState;

static int model_start(ModelState *m, double f[], const int n[], char *why, size_t len) {
    (void)f; (void)n; (void)why; (void)len;
    m->resets = 0;
    return 0;
}

static void model_evaluate(ModelState *m, double f[], const int n[], double t) {
    (void)n; (void)t;
    f[SLOT_der_x] = f[SLOT_u];
    f[SLOT_resets] = (double)m->resets;
}

static int model_event_update(ModelState *m, double f[], int n[], double t, EventUpdate *e,
                              char *why, size_t len) {
    (void)n; (void)t; (void)why; (void)len;
    if (f[SLOT_x] > f[SLOT_limit]) {
        f[SLOT_x] = 0.0;
        m->resets += 1;
        f[SLOT_resets] = (double)m->resets;
        e->values_changed = 1;
    }
    return 0;
}

static int model_step_completed(ModelState *m, const double f[], const int n[], double t) {
    (void)m; (void)n; (void)t;
    return f[SLOT_x] > f[SLOT_limit];
}
