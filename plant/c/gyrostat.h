/* The gyrostat's fixed-step integrator in C: a twin of plant/dynamics.py (Gyrostat.step without
 * sub-steps; plant/wheel_forcing.py step_mean_forcing, plant/gyrostat_rk4.py step_free and step_body_held,
 * plant/rotor_segment.py RotorSegment.angle_at), transcribed
 * expression by expression so that, compiled with -ffp-contract=off, it gives the same doubles. */
#ifndef PLANT_GYROSTAT_H
#define PLANT_GYROSTAT_H

#include <stdint.h>

/* flags of gyro_params_t */
#define GYRO_STATIC    1u   /* static imbalance at its step mean */
#define GYRO_DYNAMIC   2u   /* dynamic imbalance at its step mean */
#define GYRO_RIPPLE    4u   /* torque ripple at its step mean */
#define GYRO_RIPPLE_SCALES 8u   /* ripple amplitude k |tau| instead of k Nmax */
#define GYRO_BODY_HELD 16u  /* test stand: only the rotors move */

typedef struct {
    double jeff[9], kinv[9], axes[9];   /* J_eff, J_eff^-1, spin axes (rows), row-major */
    double iw[3];                       /* rotor axial inertia, kg m^2 */
    double u[9], v[9], pos[9];          /* transverse basis (rows) and wheel positions, m */
    double us, ud;                      /* static kg m, dynamic kg m^2 imbalance */
    double ripple_fraction, max_torque_nm, poles;
    double dynamic_phase[3], ripple_phase[3];
    uint32_t flags;
} gyro_params_t;

typedef struct {
    double q[4], w[3], om[3], th[3], t;  /* q_bi [x y z w], w_bi_sbc, wheel speeds, angles, time */
    double seg_t0, seg_h;                /* the last step, for gyro_wheel_angle_at */
    double seg_th0[3], seg_om0[3], seg_dth[3], seg_om1[3];
} gyro_state_t;

/* Gyrostat.step(tau_m, tau_e, h) for one sub-step: forcing at its step mean when enabled. */
void gyro_step(const gyro_params_t *p, gyro_state_t *s, const double tau_m[3], const double tau_e[3],
               double h);
/* gyro_step with its inputs after the state in one buffer, for a caller that crosses into C once
 * per step (the Python wrapper): io = state (GYRO_STATE_LEN doubles), tau_m[3], tau_e[3], h. */
#define GYRO_STATE_LEN 28
void gyro_step_io(const gyro_params_t *p, double *io);
/* Gyrostat.wheel_angle_at(i, t): cubic Hermite inside the last step, rad in [0, 2 pi). */
double gyro_wheel_angle_at(const gyro_state_t *s, int i, double t);

extern const uint16_t gyro_layout[];   /* sizeof params, sizeof state: the wrapper checks them */
extern const uint16_t gyro_layout_len;

#endif
