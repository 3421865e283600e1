/* Declarations shared by the hand-written kernels (collision.c, search.c, verify.c, postprocess.c, shoot.c,
   lanes.c, separation.c; collision3d.c, path3d.c, verify3d.c).
   Included after the generated model_config.h, which defines SR_FN(kind) (the robot's function
   names), SR_SZ(kind, what) (their work-array sizes), SR_NJ, SR_SUBSTEPS, SR_LANES and
   SR_HAS_LANES (lanes.c). */
#ifndef SR_KERNELS_H
#define SR_KERNELS_H

#ifndef SR_EXPORT
#define SR_EXPORT __attribute__((visibility("default")))
#endif
#define SR_MAX(a, b) ((a) > (b) ? (a) : (b))
#define SR_SHOOT_MAX_STEPS 8        /* most steps of the shooting problem (shoot.c) */

/* collision.c: for each of n configurations (sat_angle, q_1..q_NJ), out[k] = 1 if valid, else 0. */
SR_EXPORT int SR_FN(valid_configurations)(casadi_int n, const double* cfg, const double* com,
                                          const double* limits, const double* obstacles, casadi_int n_obst,
                                          const double* sat_half, double* out);

/* collision.c: one configuration's validity, obstacle clearance, clearance between the bodies
   checked against each other, and the largest distance of a body point from the CoM (out[0..3]). */
SR_EXPORT int SR_FN(configuration_clearance)(const double* cfg, const double* com, const double* limits,
                                             const double* obstacles, casadi_int n_obst, const double* sat_half,
                                             double* out);

/* collision.c: the report's clearance of n configurations given by their points (NJ + 2 rows (x, y)
   each) and satellite angles to the obstacles given (0 where a body meets one). */
SR_EXPORT void SR_FN(points_clearance)(casadi_int n, const double* sat_angle, const double* points,
                                       const double* obstacles, casadi_int n_obst, const double* sat_half,
                                       double* out);

/* separation.c: per row, the max-margin separating line (unit normal, offset b) of m moving points
   and c fixed corners and the hulls' gap (the refinement's initial lines and screening). */
SR_EXPORT int SR_FN(separations)(long long rows, long long m, long long c, const double* moving,
                                 const double* fixed, double* normal_x, double* normal_y, double* b,
                                 double* gap);

/* shoot.c: torques of `steps` propagations from x0 that bring (θ, θ̇) to target's (birrt-shoot). */
SR_EXPORT int SR_FN(shoot)(const double* x0, const double* target, const double* scale, const double* umax,
                           long long steps, long long iterations, double dt, double* u, double* states,
                           double* residual);

/* lanes.c: n propagations of x0 (2 + 2 NJ) under torques u (n x NJ) for dt, SR_LANES at a time
   (SR_WIDE_LANES where the model has the wide lane unit, it passed lanes.c's check and more than
   SR_LANES are left);
   states receives n x SR_SUBSTEPS x (2 + 2 NJ), row-major (the generated propagate's rows). */
SR_EXPORT int SR_FN(propagate_lanes)(const double* x0, const double* u, long long n, double dt,
                                     double* states);
/* lanes.c: 1 if propagate_lanes runs groups of SR_WIDE_LANES (the wide lane unit, checked against
   the narrow one at the first call), else 0. */
SR_EXPORT int SR_FN(lanes_wide_active)(void);
/* lanes.c: n PVM extensions, e from node x0[e] (2 + 2 NJ) toward seed[e] (1 + NJ) with gains[e] (the
   6 of extend_pvm), SR_LANES at a time; states receives n x SR_SUBSTEPS x (2 + 2 NJ), row-major,
   torques n x NJ. */
SR_EXPORT int SR_FN(extend_pvm_lanes)(long long n, const double* x0, const double* seed, const double* gains,
                                      double* states, double* torques);

/* collision3d.c: for each of n spatial configurations (ε (4), q_1..q_NJ), out[k] = 1 if valid. */
SR_EXPORT int SR_FN(valid_spatial)(casadi_int n, const double* cfg, const double* com, const double* limits,
                                   const double* radius, const double* boxes, casadi_int n_box,
                                   const double* spheres, casadi_int n_sph, const double* sat_boxes,
                                   casadi_int n_sat, const long long* pairs, casadi_int n_pairs, double margin,
                                   double* out);

/* collision3d.c: for each of n valid spatial configurations, out[k] = an angle (rad) by which it may
   turn about the system CoM and stay valid, or -1 if none is certain. */
SR_EXPORT int SR_FN(turn_allowance_spatial)(casadi_int n, const double* cfg, const double* com, const double* radius,
                                            const double* boxes, casadi_int n_box, const double* spheres,
                                            casadi_int n_sph, const double* sat_boxes, casadi_int n_sat,
                                            const long long* pairs, casadi_int n_pairs, double margin, double* out);

#endif
