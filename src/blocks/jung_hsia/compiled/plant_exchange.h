/* plant_exchange.h: the model-exchange half of the PumaPlant FMU (the functions
   templates/fmu_me.h asks of a model), included by plant_model.c where config.h says
   HAS_MODEL_EXCHANGE.

   The continuous states are q (rad) and q̇ (rad/s), in f[SLOT_q] and f[SLOT_qd], started at
   q0 and qd0 by model_start. Their derivatives are q̇ and q̈ = D(q)⁻¹ (τ − C(q, q̇) q̇ − G(q) −
   F(q̇)) from puma_forward_dynamics, the forward dynamics every stage of the co-simulation
   plant's RK4 step evaluates (puma_forward_lanes of puma_lanes.h), at the importer's states and
   its τ of the moment. The output qdd is that q̈, so here it depends on τ (direct feedthrough),
   where the co-simulation FMU's qdd is sampled at the end of a step.

   Event indicators: q̇_i, i = 1..3. The friction F_i = coulomb_i sgn(q̇_i) + viscous_i q̇_i
   (puma_friction.h) jumps by 2 coulomb_i where q̇_i changes sign, so the right-hand side is
   discontinuous there: an importer locates the sign change and restarts its solver at it
   rather than stepping across. Nothing changes at such an event (the plant has no discrete
   state, and sgn(0) = 0 holds no joint: no stiction), so the event update reports nothing. */
#ifndef PLANT_EXCHANGE_H
#define PLANT_EXCHANGE_H

static void model_evaluate(ModelState *s, double f[], const int n[], double t)
{
    double qdd[3];
    int i;
    (void)n; (void)t;
    puma_forward_dynamics(&s->arm, &f[SLOT_q], &f[SLOT_qd], &f[SLOT_tau], qdd);
    for (i = 0; i < 3; ++i) {
        f[SLOT_der_q + i] = f[SLOT_qd + i];
        f[SLOT_der_qd + i] = qdd[i];
        f[SLOT_qdd + i] = qdd[i];
        f[SLOT_friction_switch + i] = f[SLOT_qd + i];
    }
}

static int model_event_update(ModelState *s, double f[], int n[], double t, EventUpdate *e,
                              char *why, size_t len)
{
    (void)s; (void)f; (void)n; (void)t; (void)e; (void)why; (void)len;
    return 0;
}

static int model_step_completed(ModelState *s, const double f[], const int n[], double t)
{
    (void)s; (void)f; (void)n; (void)t;
    return 0;
}

#endif /* PLANT_EXCHANGE_H */
