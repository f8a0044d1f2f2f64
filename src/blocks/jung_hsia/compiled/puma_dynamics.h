/* puma_dynamics.h: the contract of the PUMA 560 links 1-3 dynamics (puma_dynamics.c), shared
   by the FMU and the compiled engine. Units: rad, rad/s, rad/s^2, N m, kg, m, s.
   Contract and return codes: see the docstring of blocks.codegen.puma. */
#ifndef PUMA_DYNAMICS_H
#define PUMA_DYNAMICS_H

#ifndef PUMA_API
#define PUMA_API
#endif

#define PUMA_NCOEF (64 * 39)

/* coef: row-major (64, 39) quadratic-form coefficients (D | Christoffel symbols | G) */
typedef struct { double coef[64 * 39]; double coulomb[3]; double viscous[3]; } PumaModel;

/* nominal PUMA 560 links 1-3 with motor inertia plus a point payload (kg) at payload_point
   (DH frame 3, m), Coulomb (N m) and viscous (N m s/rad) friction; 0 on success */
PUMA_API int puma_model_init(PumaModel *m, double payload_mass, const double payload_point[3],
                             const double coulomb[3], const double viscous[3]);
/* D (row-major, kg m^2), h = C(q, qd) qd and g = G(q) (N m); friction not included */
PUMA_API void puma_dynamics_terms(const PumaModel *m, const double q[3], const double qd[3],
                                  double D[9], double h[3], double g[3]);
/* qdd = D^-1 (tau - h - g - F(qd)), F = coulomb sgn(qd) + viscous qd, sgn(0) = 0 */
PUMA_API void puma_forward_dynamics(const PumaModel *m, const double q[3], const double qd[3],
                                    const double tau[3], double qdd[3]);
/* one sample of PumaPlant: x = (q, qd, qdd), RK4 with substeps steps of dt/substeps, tau held;
   returns the substeps completed with a finite state (== substeps on success), -1 on bad
   dt/substeps */
PUMA_API int puma_plant_step(const PumaModel *m, double x[9], const double tau[3], double dt,
                             int substeps);

/* puma_dynamics_terms and puma_plant_step for a caller that merged the model once (the
   compiled engine, when it sets a job up) rather than at every call: K the model's coef
   merged into the PUMA_NK numbers the evaluation reads (puma_merge_row of puma_lanes.h), fr
   its Coulomb then its viscous friction.  The arrays of a call must not overlap. */
PUMA_API void puma_terms_merged(const double *K, const double q[3], const double qd[3],
                                double D[9], double h[3], double g[3]);
PUMA_API int puma_plant_step_merged(const double *K, const double fr[6], double x[9],
                                    const double tau[3], double dt, int substeps);

#endif /* PUMA_DYNAMICS_H */
