/* The harmonic oscillator x'' = -w^2 x as one array state x = (position, velocity), for the
   array (FMI 3) and structured (FMI 2) states of the wrapper. */
typedef struct {
    int unused;
} ModelState;

static int model_start(ModelState *m, double f[], const int n[], char *why, size_t len) {
    (void)m; (void)f; (void)n; (void)why; (void)len;
    return 0;
}

static void model_evaluate(ModelState *m, double f[], const int n[], double t) {
    (void)m; (void)n; (void)t;
    f[SLOT_der_x] = f[SLOT_x + 1];
    f[SLOT_der_x + 1] = -f[SLOT_w] * f[SLOT_w] * f[SLOT_x];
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
