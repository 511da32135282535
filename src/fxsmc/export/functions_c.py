"""The paper's scalar functions in C, transcribed from :mod:`fxsmc.functions`.

The same conventions: every function is exact at x = 0 (|x|^a is 0 there for every a, sgn(0)
is 0), and |x|^a takes square-root paths for a = 0.5, -0.5, 1.5. The exponents are compile-time
constants at every call site, so the compiler folds these branches away. Coefficients that the
Python kernels recompute each call (l1, l2, l3 of eq. 16, A and B of eq. 28, delta1^(p-1) of
eq. 26) are passed in, computed once in Python by the same kernels.
"""

C_FUNCTIONS = r"""
/* sgn(x): 0 at x = 0 */
static inline real fx_sgn(real x)
{
    return x > R(0.0) ? R(1.0) : (x < R(0.0) ? R(-1.0) : R(0.0));
}

/* ax^a for ax > 0, with square-root paths for Table 1's half-integer exponents */
static inline real fx_pos_pow(real ax, real a)
{
    if (a == R(0.5))
        return fx_sqrt(ax);
    if (a == R(-0.5))
        return R(1.0) / fx_sqrt(ax);
    if (a == R(1.5))
        return ax * fx_sqrt(ax);
    return fx_pow(ax, a);
}

/* |x|^a, 0 at x = 0 for every a */
static inline real fx_abs_pow(real x, real a)
{
    const real ax = fx_fabs(x);
    return ax == R(0.0) ? R(0.0) : fx_pos_pow(ax, a);
}

/* sig^a(x) = |x|^a sgn(x), eq. (1) */
static inline real fx_sig(real x, real a)
{
    return fx_sgn(x) * fx_abs_pow(x, a);
}

/* s^p(x), eq. (15), with l1, l2, l3 of eq. (16) */
static inline real fx_s_p(real x, real p, real delta, real l1, real l2, real l3)
{
    const real ax = fx_fabs(x);
    if (ax >= delta)
        return fx_sgn(x) * fx_pos_pow(ax, p);
    return l1 * x + l2 * x * ax + l3 * x * x * x;
}

/* f^p(x) = d s^p/dx, eq. (17) */
static inline real fx_f_p(real x, real p, real delta, real l1, real l2, real l3)
{
    const real ax = fx_fabs(x);
    if (ax >= delta)
        return p * fx_pos_pow(ax, p - R(1.0));
    return l1 + R(2.0) * l2 * ax + R(3.0) * l3 * x * x;
}

/* h^q(x) = q |x|^(q-1), eq. (20) */
static inline real fx_h_q(real x, real q)
{
    return q * fx_abs_pow(x, q - R(1.0));
}

/* s1^p(x) of eq. (26): sig^p outside delta1, the chord delta1^(p-1) x inside */
static inline real fx_fixed_tsm(real x, real p, real delta1, real chord)
{
    const real ax = fx_fabs(x);
    if (ax >= delta1)
        return fx_sgn(x) * fx_pos_pow(ax, p);
    return chord * x;
}

/* d s1^p/dx of eq. (26): p |x|^(p-1) outside, delta1^(p-1) inside */
static inline real fx_fixed_tsm_slope(real x, real p, real delta1, real chord)
{
    const real ax = fx_fabs(x);
    if (ax >= delta1)
        return p * fx_pos_pow(ax, p - R(1.0));
    return chord;
}

/* s2(x) of eq. (28), corrected (the factor x before d2^|x| restored), with A and B of eq. (28) */
static inline real fx_sfsm(real x, real d2, real A, real B)
{
    const real ax = fx_fabs(x);
    if (ax >= d2)
        return fx_sgn(x) * fx_pow(ax, R(1.0) - d2);
    return A * fx_sgn(x) * fx_abs_pow(x, R(2.0) - d2) + B * x * fx_pow(d2, ax);
}

/* d s2/dx of the corrected eq. (28); ln_d2 = ln(d2) */
static inline real fx_sfsm_slope(real x, real d2, real A, real B, real ln_d2)
{
    const real ax = fx_fabs(x);
    if (ax >= d2)
        return (R(1.0) - d2) * fx_pow(ax, -d2);
    return A * (R(2.0) - d2) * fx_abs_pow(x, R(1.0) - d2) + B * fx_pow(d2, ax) * (R(1.0) + ax * ln_d2);
}

/* out += scale * A x (A not const: C99 does not convert real (*)[N] to const real (*)[N]) */
static inline void fx_matvec_add(real A[N][N], const real x[N], real out[N], real scale)
{
    int i, j;
    for (i = 0; i < N; ++i) {
        real acc = R(0.0);
        for (j = 0; j < N; ++j)
            acc += A[i][j] * x[j];
        out[i] += scale * acc;
    }
}

/* ||x|| */
static inline real fx_norm(const real x[N])
{
    real acc = R(0.0);
    int i;
    for (i = 0; i < N; ++i)
        acc += x[i] * x[i];
    return fx_sqrt(acc);
}
"""
