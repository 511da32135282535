/* Plain C reference of the benchmark closed loop: FCFSMC (eqs. 30-35, 67, M0 = nominal model)
 * on the two-link arm of eq. (68), reference (69), no disturbance, fixed step, Table 3 metrics
 * on every step. Written the way a C programmer would, for n = 2; it is the practical limit
 * the compiled Python core is measured against (benchmarks/bench_simulator.py, and from many
 * starts benchmarks/bench_batch.py). */
#include <math.h>

typedef struct { double l1, l2, m1, m2, I1, I2, g; } Arm;

static void terms(const Arm *a, const double *q, const double *dq, double M[2][2], double *cq, double *G) {
    double c2 = cos(q[1]), s2 = sin(q[1]), k = a->m2 * a->l1 * a->l2;
    M[0][0] = (a->m1 + a->m2) * a->l1 * a->l1 + a->m2 * a->l2 * a->l2 + 2 * k * c2 + a->I1;
    M[0][1] = M[1][0] = a->m2 * a->l2 * a->l2 + k * c2;
    M[1][1] = a->m2 * a->l2 * a->l2 + a->I2;
    cq[0] = -k * s2 * dq[1] * (2 * dq[0] + dq[1]);
    cq[1] = k * s2 * dq[0] * dq[0];
    double c12 = cos(q[0] + q[1]);
    G[0] = (a->m1 + a->m2) * a->g * a->l1 * cos(q[0]) + a->m2 * a->g * a->l2 * c12;
    G[1] = a->m2 * a->l2 * a->g * c12;
}

static void accel(const Arm *a, const double *q, const double *dq, const double *tau, double *ddq) {
    double M[2][2], cq[2], G[2];
    terms(a, q, dq, M, cq, G);
    double r0 = tau[0] - cq[0] - G[0], r1 = tau[1] - cq[1] - G[1];
    double det = M[0][0] * M[1][1] - M[0][1] * M[1][0];
    ddq[0] = (M[1][1] * r0 - M[0][1] * r1) / det;
    ddq[1] = (M[0][0] * r1 - M[1][0] * r0) / det;
}

static double sgn(double x) { return (x > 0) - (x < 0); }
static double sigp(double x, double a) { return x == 0 ? 0 : sgn(x) * pow(fabs(x), a); }

/* out: settle[2], tmin[2], tmax[2], tv, mae, energy_sum. p and q are runtime values, as the
 * gains of the compiled Python loop are. */
static void run_one(const double *q0, const double *dq0, double t_final, double dt, int rk4, double p, double qq,
                    double *out) {
    Arm tr = {1.0, 0.8, 0.5, 1.5, 5.0, 5.0, 9.81}, nom = {1.0, 0.8, 0.6, 1.8, 6.0, 6.0, 9.81};
    const double delta = 0.01, r = 1.2, k = 1, K0 = 2, K1 = 2, K2 = 2;
    const double b0 = 12, b1 = 2.2, b2 = 2.8, m1 = 0.09, m2 = 0.2, s0 = 5e-3, thr = 1e-4;
    const double gamma = (m2 - m1) / (m2 + m1);
    const double l1 = (0.5 * p * p - 2.5 * p + 3) * pow(delta, p - 1);
    const double l2 = (-p * p + 4 * p - 3) * pow(delta, p - 2);
    const double l3 = (0.5 * p * p - 1.5 * p + 1) * pow(delta, p - 3);
    double q[2] = {q0[0], q0[1]}, dq[2] = {dq0[0], dq0[1]}, tau[2], prev[2] = {0, 0};
    double settle[2] = {NAN, NAN}, tmin[2] = {INFINITY, INFINITY}, tmax[2] = {-INFINITY, -INFINITY};
    double tv = 0, abs_e = 0, esum = 0;
    long steps = (long)floor(t_final / dt + 1e-9);
    for (long n = 0; n <= steps; n++) {
        double t = n * dt, x1 = exp(-t), x4 = exp(-4 * t);
        double qd[2] = {1.25 - 1.4 * x1 + 0.35 * x4, 1.25 + x1 - 0.25 * x4};
        double dqd[2] = {1.4 * x1 - 1.4 * x4, -x1 + x4};
        double ddqd[2] = {-1.4 * x1 + 5.6 * x4, x1 - 4 * x4};
        double M[2][2], cq[2], G[2], s[2], v[2], t0[2], t1[2];
        terms(&nom, q, dq, M, cq, G);
        for (int i = 0; i < 2; i++) {
            double e = q[i] - qd[i], de = dq[i] - dqd[i], ae = fabs(e), sp, fp;
            if (ae >= delta) { sp = sgn(e) * pow(ae, p); fp = p * pow(ae, p - 1); }
            else { sp = l1 * e + l2 * e * ae + l3 * e * e * e; fp = l1 + 2 * l2 * ae + 3 * l3 * e * e; }
            s[i] = de + K1 * sp + K2 * sigp(e, qq);
            v[i] = (K1 * fp + K2 * qq * (ae == 0 ? 0 : pow(ae, qq - 1))) * de;
        }
        for (int i = 0; i < 2; i++) {
            t0[i] = M[i][0] * ddqd[0] + M[i][1] * ddqd[1] + cq[i] + G[i];
            t1[i] = -K0 * sigp(s[i], r) - (M[i][0] * v[0] + M[i][1] * v[1]);
        }
        double nq = sqrt(q[0] * q[0] + q[1] * q[1]), ndq2 = dq[0] * dq[0] + dq[1] * dq[1];
        double n01 = sqrt((t0[0] + t1[0]) * (t0[0] + t1[0]) + (t0[1] + t1[1]) * (t0[1] + t1[1]));
        double u = (k + b0 + b1 * nq + b2 * ndq2 + gamma * n01) / (1 - gamma);
        double den = sqrt(s[0] * s[0] + s[1] * s[1]) + s0;
        for (int i = 0; i < 2; i++) {
            tau[i] = t0[i] + t1[i] - s[i] / den * u;
            double e = q[i] - qd[i];
            if (fabs(e) >= thr) settle[i] = NAN; else if (isnan(settle[i])) settle[i] = t;
            if (tau[i] < tmin[i]) tmin[i] = tau[i];
            if (tau[i] > tmax[i]) tmax[i] = tau[i];
            if (n > 0) tv += fabs(tau[i] - prev[i]);
            prev[i] = tau[i];
            abs_e += fabs(e);
            esum += tau[i] * tau[i];
        }
        if (n == steps) break;
        if (!rk4) {
            double a[2];
            accel(&tr, q, dq, tau, a);
            for (int i = 0; i < 2; i++) { dq[i] += dt * a[i]; q[i] += dt * dq[i]; }
        } else {
            double k1q[2], k1v[2], k2q[2], k2v[2], k3q[2], k3v[2], k4q[2], k4v[2], qs[2], vs[2];
            accel(&tr, q, dq, tau, k1v);
            for (int i = 0; i < 2; i++) { k1q[i] = dq[i]; qs[i] = q[i] + 0.5 * dt * k1q[i]; vs[i] = dq[i] + 0.5 * dt * k1v[i]; }
            accel(&tr, qs, vs, tau, k2v);
            for (int i = 0; i < 2; i++) { k2q[i] = vs[i]; qs[i] = q[i] + 0.5 * dt * k2q[i]; vs[i] = dq[i] + 0.5 * dt * k2v[i]; }
            accel(&tr, qs, vs, tau, k3v);
            for (int i = 0; i < 2; i++) { k3q[i] = vs[i]; qs[i] = q[i] + dt * k3q[i]; vs[i] = dq[i] + dt * k3v[i]; }
            accel(&tr, qs, vs, tau, k4v);
            for (int i = 0; i < 2; i++) {
                k4q[i] = vs[i];
                q[i] += dt / 6 * (k1q[i] + 2 * k2q[i] + 2 * k3q[i] + k4q[i]);
                dq[i] += dt / 6 * (k1v[i] + 2 * k2v[i] + 2 * k3v[i] + k4v[i]);
            }
        }
    }
    out[0] = settle[0]; out[1] = settle[1]; out[2] = tmin[0]; out[3] = tmin[1];
    out[4] = tmax[0]; out[5] = tmax[1]; out[6] = tv; out[7] = abs_e / (2.0 * (steps + 1)); out[8] = esum;
}

/* the paper's start q(0) = [1.0, 1.5], q̇(0) = 0 (benchmarks/bench_simulator.py) */
void run(double t_final, double dt, int rk4, double p, double qq, double *out) {
    static const double q0[2] = {1.0, 1.5}, dq0[2] = {0.0, 0.0};
    run_one(q0, dq0, t_final, dt, rk4, p, qq, out);
}

/* many starts (benchmarks/bench_batch.py), RK4; q0s, dq0s: runs x 2, out: runs x 9 as run's.
 * Serial with gcc -O2; with -fopenmp the runs are shared by threads (dynamic schedule). */
void run_batch(long runs, const double *q0s, const double *dq0s, double t_final, double dt, double p, double qq,
               double *out) {
#pragma omp parallel for schedule(dynamic, 8)
    for (long r = 0; r < runs; r++) run_one(q0s + 2 * r, dq0s + 2 * r, t_final, dt, 1, p, qq, out + 9 * r);
}
