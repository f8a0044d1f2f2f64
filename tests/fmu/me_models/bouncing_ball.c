/* A ball falling under gravity g and bouncing on the floor h = 0 with restitution e: states
   h (m) and v (m/s), event indicator z = h. At a bounce (z reached 0 while falling) the event
   update puts it on the floor, h = 0, and reverses v to -e v; once the ball comes back slower than V_REST it rests on the
   floor. The test model of blocks' model-exchange FMU wrapper (fmu_me.h). */
#define V_REST 0.1 /* m/s */

typedef struct {
    int resting;
} ModelState;

static int model_start(ModelState *m, double f[], const int n[], char *why, size_t len) {
    (void)n;
    m->resting = 0;
    if (!(f[SLOT_e] >= 0.0 && f[SLOT_e] <= 1.0)) {
        snprintf(why, len, "restitution e = %g must be in [0, 1]", f[SLOT_e]);
        return 1;
    }
    return 0;
}

static void model_evaluate(ModelState *m, double f[], const int n[], double t) {
    (void)n; (void)t;
    f[SLOT_der_h] = m->resting ? 0.0 : f[SLOT_v];
    f[SLOT_der_v] = m->resting ? 0.0 : -f[SLOT_g];
    f[SLOT_z] = m->resting ? 1.0 : f[SLOT_h];
}

static int model_event_update(ModelState *m, double f[], int n[], double t, EventUpdate *e,
                              char *why, size_t len) {
    (void)n; (void)t; (void)why; (void)len;
    if (!m->resting && f[SLOT_h] <= 0.0 && f[SLOT_v] < 0.0) {
        f[SLOT_h] = 0.0; /* on the floor, not below it (z = 0: no second crossing upwards) */
        f[SLOT_v] = -f[SLOT_e] * f[SLOT_v];
        if (f[SLOT_v] < V_REST) {
            m->resting = 1;
            f[SLOT_h] = 0.0;
            f[SLOT_v] = 0.0;
        }
        e->values_changed = 1;
    }
    return 0;
}

static int model_step_completed(ModelState *m, const double f[], const int n[], double t) {
    (void)m; (void)f; (void)n; (void)t;
    return 0;
}
