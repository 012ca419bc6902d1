/* Twin of plant/dynamics.py's step-mean integrator; see gyrostat.h. Every expression keeps the
 * Python one's order of operations (Python floats are IEEE doubles, math.sin / cos / sqrt are
 * libm's), and Python's float % is py_mod below, so both give the same bits. */
#include "gyrostat.h"

#include <math.h>

#define TWO_PI (2.0 * 3.141592653589793)

const uint16_t gyro_layout[] = {(uint16_t)sizeof(gyro_params_t), (uint16_t)sizeof(gyro_state_t),
                                 (uint16_t)(GYRO_STATE_LEN * sizeof(double))};
const uint16_t gyro_layout_len = 3;

/* CPython's float_rem: fmod, then the sign of the divisor. */
static double py_mod(double x, double y)
{
    double m = fmod(x, y);
    if (m != 0.0) {
        if ((y < 0.0) != (m < 0.0)) {
            m += y;
        }
    } else {
        m = copysign(0.0, y);
    }
    return m;
}

/* plant/wheel_disturbances.py rotating_mean_factor */
static double rotating_mean_factor(double adv)
{
    double x = 0.5 * adv;
    if (fabs(x) < 1e-6) {
        return 1.0 - x * x / 6.0;
    }
    return sin(x) / x;
}

/* plant/wheel_forcing.py step_mean_forcing: tau_m and tau_e with the wheel forcing at its step mean. */
static void step_mean_forcing(const gyro_params_t *p, const gyro_state_t *s, const double motor[3],
                              const double ext[3], double h, double tau_m[3], double tau_e[3])
{
    double ex = ext[0], ey = ext[1], ez = ext[2];
    int i;
    for (i = 0; i < 3; i++) {
        tau_m[i] = motor[i];
    }
    for (i = 0; i < 3; i++) {
        double om_mid = s->om[i] + 0.5 * tau_m[i] * h / p->iw[i];
        double adv = om_mid * h;
        double th_mid = s->th[i] + 0.5 * adv;
        const double *u = &p->u[3 * i], *v = &p->v[3 * i];
        double f = rotating_mean_factor(adv);
        if (p->flags & GYRO_STATIC) {      /* static_imbalance_torque_sbc */
            double m = p->us * om_mid * om_mid;
            double c = m * cos(th_mid), sn = m * sin(th_mid);
            double fx = c * u[0] + sn * v[0], fy = c * u[1] + sn * v[1], fz = c * u[2] + sn * v[2];
            const double *r = &p->pos[3 * i];
            double dx = r[1] * fz - r[2] * fy, dy = r[2] * fx - r[0] * fz, dz = r[0] * fy - r[1] * fx;
            ex = ex + f * dx;
            ey = ey + f * dy;
            ez = ez + f * dz;
        }
        if (p->flags & GYRO_DYNAMIC) {     /* dynamic_imbalance_torque_sbc */
            double m = p->ud * om_mid * om_mid;
            double c = m * cos(th_mid + p->dynamic_phase[i]), sn = m * sin(th_mid + p->dynamic_phase[i]);
            double dx = c * u[0] + sn * v[0], dy = c * u[1] + sn * v[1], dz = c * u[2] + sn * v[2];
            ex = ex + f * dx;
            ey = ey + f * dy;
            ez = ez + f * dz;
        }
        if (p->flags & GYRO_RIPPLE) {
            double pa = p->poles * th_mid + p->ripple_phase[i];
            double amp = (p->flags & GYRO_RIPPLE_SCALES) ? p->ripple_fraction * fabs(motor[i])
                                                         : p->ripple_fraction * p->max_torque_nm;
            tau_m[i] += amp * sin(pa) * rotating_mean_factor(p->poles * adv);
        }
    }
    tau_e[0] = ex;
    tau_e[1] = ey;
    tau_e[2] = ez;
}

/* plant/gyrostat_rk4.py step_body_held */
static void step_body_held(const gyro_params_t *p, gyro_state_t *s, const double tau_m[3], double h)
{
    int i;
    for (i = 0; i < 3; i++) {
        double om0 = s->om[i];
        double acc = tau_m[i] / p->iw[i];
        s->om[i] = om0 + acc * h;
        s->th[i] = py_mod(s->th[i] + om0 * h + 0.5 * acc * h * h, TWO_PI);
    }
    s->t += h;
}

typedef struct { double dw[3], dq[4]; } deriv_t;

/* the f of plant/gyrostat_rk4.py step_free (no torque callback) */
static void rates(const gyro_params_t *p, const double c[3], double wx, double wy, double wz,
                  double qx, double qy, double qz, double qw, double hx, double hy, double hz, deriv_t *d)
{
    const double *j = p->jeff, *k = p->kinv;
    double lx = j[0] * wx + j[1] * wy + j[2] * wz + hx;
    double ly = j[3] * wx + j[4] * wy + j[5] * wz + hy;
    double lz = j[6] * wx + j[7] * wy + j[8] * wz + hz;
    double rx = c[0] - (wy * lz - wz * ly);
    double ry = c[1] - (wz * lx - wx * lz);
    double rz = c[2] - (wx * ly - wy * lx);
    d->dw[0] = k[0] * rx + k[1] * ry + k[2] * rz;
    d->dw[1] = k[3] * rx + k[4] * ry + k[5] * rz;
    d->dw[2] = k[6] * rx + k[7] * ry + k[8] * rz;
    d->dq[0] = 0.5 * (wz * qy - wy * qz + qw * wx);
    d->dq[1] = 0.5 * (wx * qz - wz * qx + qw * wy);
    d->dq[2] = 0.5 * (wy * qx - wx * qy + qw * wz);
    d->dq[3] = -0.5 * (wx * qx + wy * qy + wz * qz);
}

/* plant/gyrostat_rk4.py step_free */
static void step_rk4(const gyro_params_t *p, gyro_state_t *s, const double tau_m[3], const double tau_e[3],
                     double h)
{
    const double *a = p->axes, *iw = p->iw;
    double wx = s->w[0], wy = s->w[1], wz = s->w[2];
    double qx = s->q[0], qy = s->q[1], qz = s->q[2], qw = s->q[3];
    double o0 = s->om[0], o1 = s->om[1], o2 = s->om[2];
    double t0 = tau_m[0], t1 = tau_m[1], t2 = tau_m[2];
    double h0 = iw[0] * (o0 + a[0] * wx + a[1] * wy + a[2] * wz);
    double h1 = iw[1] * (o1 + a[3] * wx + a[4] * wy + a[5] * wz);
    double h2 = iw[2] * (o2 + a[6] * wx + a[7] * wy + a[8] * wz);
    double hbx = a[0] * h0 + a[3] * h1 + a[6] * h2;
    double hby = a[1] * h0 + a[4] * h1 + a[7] * h2;
    double hbz = a[2] * h0 + a[5] * h1 + a[8] * h2;
    double tbx = a[0] * t0 + a[3] * t1 + a[6] * t2;
    double tby = a[1] * t0 + a[4] * t1 + a[7] * t2;
    double tbz = a[2] * t0 + a[5] * t1 + a[8] * t2;
    double c[3];
    double hh = 0.5 * h, h6, hh2, t = s->t;
    double hmx, hmy, hmz, w2x, w2y, w2z, w3x, w3y, w3z, w4x, w4y, w4z, nwx, nwy, nwz, inv, sx, sy, sz;
    double h0n, h1n, h2n;
    deriv_t k1, k2, k3, k4;
    c[0] = tau_e[0] - tbx;
    c[1] = tau_e[1] - tby;
    c[2] = tau_e[2] - tbz;
    rates(p, c, wx, wy, wz, qx, qy, qz, qw, hbx, hby, hbz, &k1);
    hmx = hbx + hh * tbx;
    hmy = hby + hh * tby;
    hmz = hbz + hh * tbz;
    w2x = wx + hh * k1.dw[0];
    w2y = wy + hh * k1.dw[1];
    w2z = wz + hh * k1.dw[2];
    rates(p, c, w2x, w2y, w2z, qx + hh * k1.dq[0], qy + hh * k1.dq[1], qz + hh * k1.dq[2],
          qw + hh * k1.dq[3], hmx, hmy, hmz, &k2);
    w3x = wx + hh * k2.dw[0];
    w3y = wy + hh * k2.dw[1];
    w3z = wz + hh * k2.dw[2];
    rates(p, c, w3x, w3y, w3z, qx + hh * k2.dq[0], qy + hh * k2.dq[1], qz + hh * k2.dq[2],
          qw + hh * k2.dq[3], hmx, hmy, hmz, &k3);
    w4x = wx + h * k3.dw[0];
    w4y = wy + h * k3.dw[1];
    w4z = wz + h * k3.dw[2];
    rates(p, c, w4x, w4y, w4z, qx + h * k3.dq[0], qy + h * k3.dq[1], qz + h * k3.dq[2],
          qw + h * k3.dq[3], hbx + h * tbx, hby + h * tby, hbz + h * tbz, &k4);
    h6 = h / 6.0;
    nwx = wx + h6 * (k1.dw[0] + 2.0 * (k2.dw[0] + k3.dw[0]) + k4.dw[0]);
    nwy = wy + h6 * (k1.dw[1] + 2.0 * (k2.dw[1] + k3.dw[1]) + k4.dw[1]);
    nwz = wz + h6 * (k1.dw[2] + 2.0 * (k2.dw[2] + k3.dw[2]) + k4.dw[2]);
    qx += h6 * (k1.dq[0] + 2.0 * (k2.dq[0] + k3.dq[0]) + k4.dq[0]);
    qy += h6 * (k1.dq[1] + 2.0 * (k2.dq[1] + k3.dq[1]) + k4.dq[1]);
    qz += h6 * (k1.dq[2] + 2.0 * (k2.dq[2] + k3.dq[2]) + k4.dq[2]);
    qw += h6 * (k1.dq[3] + 2.0 * (k2.dq[3] + k3.dq[3]) + k4.dq[3]);
    inv = 1.0 / sqrt(qx * qx + qy * qy + qz * qz + qw * qw);
    s->q[0] = qx * inv;
    s->q[1] = qy * inv;
    s->q[2] = qz * inv;
    s->q[3] = qw * inv;
    s->w[0] = nwx;
    s->w[1] = nwy;
    s->w[2] = nwz;
    sx = h6 * (wx + 2.0 * (w2x + w3x) + w4x);
    sy = h6 * (wy + 2.0 * (w2y + w3y) + w4y);
    sz = h6 * (wz + 2.0 * (w2z + w3z) + w4z);
    h0n = h0 + h * t0;
    h1n = h1 + h * t1;
    h2n = h2 + h * t2;
    s->om[0] = h0n / iw[0] - (a[0] * nwx + a[1] * nwy + a[2] * nwz);
    s->om[1] = h1n / iw[1] - (a[3] * nwx + a[4] * nwy + a[5] * nwz);
    s->om[2] = h2n / iw[2] - (a[6] * nwx + a[7] * nwy + a[8] * nwz);
    hh2 = h * hh;
    s->th[0] = py_mod(s->th[0] + (h * h0 + hh2 * t0) / iw[0] - (a[0] * sx + a[1] * sy + a[2] * sz), TWO_PI);
    s->th[1] = py_mod(s->th[1] + (h * h1 + hh2 * t1) / iw[1] - (a[3] * sx + a[4] * sy + a[5] * sz), TWO_PI);
    s->th[2] = py_mod(s->th[2] + (h * h2 + hh2 * t2) / iw[2] - (a[6] * sx + a[7] * sy + a[8] * sz), TWO_PI);
    s->t = t + h;
}

void gyro_step(const gyro_params_t *p, gyro_state_t *s, const double tau_m[3], const double tau_e[3],
               double h)
{
    double th0[3], om0[3], t0 = s->t;
    int i;
    for (i = 0; i < 3; i++) {
        th0[i] = s->th[i];
        om0[i] = s->om[i];
    }
    if (p->flags & GYRO_BODY_HELD) {
        step_body_held(p, s, tau_m, h);
    } else if (!(p->flags & (GYRO_STATIC | GYRO_DYNAMIC | GYRO_RIPPLE))) {
        step_rk4(p, s, tau_m, tau_e, h);
    } else {
        double m[3], e[3];
        step_mean_forcing(p, s, tau_m, tau_e, h, m, e);
        step_rk4(p, s, m, e, h);
    }
    s->seg_t0 = t0;
    s->seg_h = h;
    for (i = 0; i < 3; i++) {
        double guess = 0.5 * (om0[i] + s->om[i]) * h;
        double d = py_mod(s->th[i] - th0[i] - guess + 3.141592653589793, TWO_PI) - 3.141592653589793;
        s->seg_th0[i] = th0[i];
        s->seg_om0[i] = om0[i];
        s->seg_om1[i] = s->om[i];
        s->seg_dth[i] = guess + d;
    }
}

void gyro_step_io(const gyro_params_t *p, double *io)
{
    gyro_step(p, (gyro_state_t *)io, io + GYRO_STATE_LEN, io + GYRO_STATE_LEN + 3, io[GYRO_STATE_LEN + 6]);
}

double gyro_wheel_angle_at(const gyro_state_t *s, int i, double t)
{
    double h = s->seg_h, x, x2, x3, th;
    if (h <= 0.0) {
        return s->th[i];
    }
    x = (t - s->seg_t0) / h;
    x = x < 0.0 ? 0.0 : x > 1.0 ? 1.0 : x;
    x2 = x * x;
    x3 = x2 * x;
    th = (s->seg_th0[i] + (3.0 * x2 - 2.0 * x3) * s->seg_dth[i]
          + h * ((x3 - 2.0 * x2 + x) * s->seg_om0[i] + (x3 - x2) * s->seg_om1[i]));
    return py_mod(th, TWO_PI);
}
