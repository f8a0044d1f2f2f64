/* model.c of the PumaPlant FMU: the FMU's view of blocks.arm.plant.PumaPlant.
   The dynamics are the generated puma_dynamics.c (blocks.codegen), compiled into this
   translation unit with every function static. Co-simulation: outputs depend on the state
   only, q̈ is the acceleration at the end of the last step under the held torque (0 before
   the first step). Model exchange (config.h's HAS_MODEL_EXCHANGE): plant_exchange.h. */
#define PUMA_API static
#include "puma_dynamics.h"
#include "puma_dynamics.c"

typedef struct {
    PumaModel arm; /* coefficients of the arm with this instance's payload and friction */
    double x[9];   /* q (rad), q̇ (rad/s), q̈ (rad/s²) */
} ModelState;

static const char *const INIT_FAILURES[] = {
    "", "payload_mass must be finite and >= 0", "payload_point must be finite",
    "coulomb must be finite and >= 0", "viscous must be finite and >= 0"};

static int model_start(ModelState *s, double f[], const int n[], char *why, size_t len) {
    int rc = puma_model_init(&s->arm, f[SLOT_payload_mass], &f[SLOT_payload_point],
                             &f[SLOT_coulomb], &f[SLOT_viscous]);
    (void)n;
    /* co-simulation steps the plant (puma_plant_step), model exchange evaluates its forward
       dynamics (puma_forward_dynamics): the contract functions an FMU does not call are
       compiled in all the same, and a static function never referred to is a warning (an
       error under -Werror) */
    (void)puma_dynamics_terms;
    (void)puma_forward_dynamics;
    (void)puma_plant_step;
    if (rc != 0) {
        snprintf(why, len, "%s", rc >= 1 && rc <= 4 ? INIT_FAILURES[rc] : "the arm could not be built");
        return 1;
    }
    memcpy(&s->x[0], &f[SLOT_q0], 3 * sizeof(double));
    memcpy(&s->x[3], &f[SLOT_qd0], 3 * sizeof(double));
    s->x[6] = s->x[7] = s->x[8] = 0.0;
    /* model exchange's continuous states live in f[] (co-simulation overwrites them from x) */
    memcpy(&f[SLOT_q], &f[SLOT_q0], 3 * sizeof(double));
    memcpy(&f[SLOT_qd], &f[SLOT_qd0], 3 * sizeof(double));
    return 0;
}

#if HAS_CO_SIMULATION
static void model_outputs(ModelState *s, double f[]) {
    memcpy(&f[SLOT_q], &s->x[0], 3 * sizeof(double));
    memcpy(&f[SLOT_qd], &s->x[3], 3 * sizeof(double));
    memcpy(&f[SLOT_qdd], &s->x[6], 3 * sizeof(double));
}

static int model_step(ModelState *s, double f[], const int n[], double h, double *reached,
                      char *why, size_t len) {
    int substeps = n[SLOT_substeps];
    int done = puma_plant_step(&s->arm, s->x, &f[SLOT_tau], h, substeps);
    if (done == substeps) {
        *reached = h;
        return STEP_DONE;
    }
    if (done < 0) {
        snprintf(why, len, "puma_plant_step refused h = %g s with %d substeps", h, substeps);
        return STEP_REFUSED;
    }
    *reached = done * (h / substeps);
    snprintf(why, len, "the state overflowed in RK4 substep %d of %d", done + 1, substeps);
    return STEP_PARTIAL;
}
#endif

#if HAS_MODEL_EXCHANGE
#include "plant_exchange.h"
#endif
