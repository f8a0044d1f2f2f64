/* Van der Pol's oscillator x0' = x1, x1' = mu (1 - x0^2) x1 - x0 (dimensionless, mu in 1/s
   scaled away): a smooth nonlinear model without events. */
typedef struct {
    int unused;
} ModelState;

static int model_start(ModelState *m, double f[], const int n[], char *why, size_t len) {
    (void)m; (void)f; (void)n; (void)why; (void)len;
    return 0;
}

static void model_evaluate(ModelState *m, double f[], const int n[], double t) {
    (void)m; (void)n; (void)t;
    f[SLOT_der_x0] = f[SLOT_x1];
    f[SLOT_der_x1] = f[SLOT_mu] * (1.0 - f[SLOT_x0] * f[SLOT_x0]) * f[SLOT_x1] - f[SLOT_x0];
}

static int model_event_update(ModelState *m, double f[], int n[], double t, EventUpdate *e,
                              char *why, size_t len) {
    (void)m; (void)f; (void)n; (void)t; (void)e; (void)why; (void)len;
    return 0;
}

static int model_step_completed(ModelState *m, const double f[], const int n[], double t) {
    (void)m; (void)f; (void)n; (void)t;
    return 0;
}
