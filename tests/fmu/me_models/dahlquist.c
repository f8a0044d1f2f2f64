/* Dahlquist's test equation x' = k x (k in 1/s), with a kick: at the time event t_kick (s)
   the state jumps by kick; at the time event t_stop (s) the model ends the simulation. Both
   interfaces: model exchange (derivative, time events) and co-simulation (the exact solution
   over each step, kick included; t_stop is model exchange's only). */
typedef struct {
    double t;   /* s: the time a co-simulation step has reached */
    int kicked; /* the kick has happened */
} ModelState;

static int model_start(ModelState *m, double f[], const int n[], char *why, size_t len) {
    (void)f; (void)n; (void)why; (void)len;
    m->t = 0.0;
    m->kicked = 0;
    return 0;
}

/* co-simulation */
static void model_outputs(ModelState *m, double f[]) { (void)m; (void)f; }

static int model_step(ModelState *m, double f[], const int n[], double h, double *reached,
                      char *why, size_t len) {
    double end = m->t + h;
    (void)n; (void)why; (void)len;
    if (!m->kicked && f[SLOT_t_kick] <= end) {
        f[SLOT_x] = f[SLOT_x] * exp(f[SLOT_k] * (f[SLOT_t_kick] - m->t)) + f[SLOT_kick];
        m->t = f[SLOT_t_kick];
        m->kicked = 1;
    }
    f[SLOT_x] *= exp(f[SLOT_k] * (end - m->t));
    m->t = end;
    *reached = h;
    return STEP_DONE;
}

/* model exchange */
static void model_evaluate(ModelState *m, double f[], const int n[], double t) {
    (void)m; (void)n; (void)t;
    f[SLOT_der_x] = f[SLOT_k] * f[SLOT_x];
}

static int model_event_update(ModelState *m, double f[], int n[], double t, EventUpdate *e,
                              char *why, size_t len) {
    (void)n;
    if (!m->kicked && t >= f[SLOT_t_kick]) {
        f[SLOT_x] += f[SLOT_kick];
        m->kicked = 1;
        e->values_changed = 1;
    }
    if (t >= f[SLOT_t_stop]) {
        e->terminate = 1;
        snprintf(why, len, "t_stop = %g s reached", f[SLOT_t_stop]);
        return 0;
    }
    e->next_time_defined = 1;
    e->next_time = m->kicked ? f[SLOT_t_stop] : fmin(f[SLOT_t_kick], f[SLOT_t_stop]);
    return 0;
}

static int model_step_completed(ModelState *m, const double f[], const int n[], double t) {
    (void)m; (void)f; (void)n; (void)t;
    return 0;
}
