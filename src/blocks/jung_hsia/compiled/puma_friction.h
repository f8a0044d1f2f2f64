/* puma_friction.h: the joint friction law of blocks.jung_hsia.robot (the plant's forward dynamics in
   puma_lanes.h and the computed-torque law in puma_batch.c both add it) */
#ifndef PUMA_FRICTION_H
#define PUMA_FRICTION_H

/* F = coulomb sgn(qd) + viscous qd (N m), sgn(0) = 0, summed in blocks.jung_hsia.robot's order */
static inline double puma_friction(double coulomb, double viscous, double qd)
{
    const double sgn = (qd > 0.0) - (qd < 0.0);
    return coulomb * sgn + viscous * qd;
}

#endif /* PUMA_FRICTION_H */
