/* Exact inverse location (ground -> image) on the line + detector tables.
 * numpy twin: orthorect.model.locate.image_from_ground on orthorect.model.tables.TableModel;
 * host wrapper: orthorect.engine.inverse.
 * inverse_newton (the grid nodes, inverse_points): Newton on the two tangent residuals with a
 * forward-difference 2x2 Jacobian (step 1e-3 px), the twin's own iteration, started from the
 * scene's affine guess [x - c, y - c, z - c, 1] -> (line, sample).
 * inverse_newton_fast (every pixel, ortho_exact in grid3d.cl): the same residuals and root with
 * an analytic Jacobian and no library call (sin, cos and the normal radius's square root by
 * polynomials, the detectors' tangents from a table of them), and a step inside the tables'
 * linear segments accepted at once (below): one iteration from the grid's first guess. */
#include "common.h"

inline double2 inverse_residual(const line_table *lt, const detector_table *dt, double line,
                                double sample, double3 p) {
    return ground_tangents(lt, line, p) - detector_tangents(dt, line, sample);
}

/* Newton from (line, sample); returns the solution, NaN when it did not converge.
 * One Jacobian column by a step in line (the line state is interpolated twice per iteration),
 * one by a step in sample (only the detector table is evaluated again). */
inline double2 inverse_newton(const line_table *lt, const detector_table *dt, double3 p,
                              double line, double sample, double tol, int max_iter,
                              double limit) {
    const double eps = 1e-3;
    const int line_dependent = dt->cx[1] != 0.0 || dt->cy[1] != 0.0;
    for (int it = 0; it < max_iter; it++) {
        double2 g0 = ground_tangents(lt, line, p);
        double2 g1 = ground_tangents(lt, line + eps, p);
        double2 d0 = detector_tangents(dt, line, sample);
        double2 d1 = line_dependent ? detector_tangents(dt, line + eps, sample) : d0;
        double2 ds = detector_tangents(dt, line, sample + eps);
        double2 f0 = g0 - d0;
        double2 fl = (g1 - d1 - f0) / eps;
        double2 fs = (d0 - ds) / eps;
        double det = fl.x * fs.y - fs.x * fl.y;
        double dl = -(fs.y * f0.x - fs.x * f0.y) / det;
        double dsm = -(fl.x * f0.y - fl.y * f0.x) / det;
        if (!isfinite(dl) || !isfinite(dsm)) return (double2)(NAN, NAN);
        dl = clamp(dl, -limit, limit);
        dsm = clamp(dsm, -limit, limit);
        line += dl;
        sample += dsm;
        if (fabs(dl) < tol && fabs(dsm) < tol) return (double2)(line, sample);
    }
    return (double2)(NAN, NAN);
}

/* the scene's affine guess [x - c, y - c, z - c, 1] -> (line, sample) */
ALWAYS_INLINE double2 affine_start(__constant const double *guess, double3 p) {
    double3 c = (double3)(guess[0], guess[1], guess[2]);
    double3 d = p - c;
    return (double2)(d.x * guess[3] + d.y * guess[5] + d.z * guess[7] + guess[9],
                     d.x * guess[4] + d.y * guess[6] + d.z * guess[8] + guess[10]);
}

/* inverse_newton from the affine guess */
inline double2 inverse_exact(const line_table *lt, const detector_table *dt,
                             __constant const double *guess, double3 p, double tol,
                             int max_iter, double limit) {
    double2 ls = affine_start(guess, p);
    return inverse_newton(lt, dt, p, ls.x, ls.y, tol, max_iter, limit);
}

/* ---- the fast per-pixel Newton ---- */

/* (sin x, cos x) for |x| <= 1e3 without a library call (PoCL's sin, cos and tan are calls of
 * ~16 ns each here, ~16 of them per pixel before): x = k pi/2 + r, |r| <= pi/4, with pi/2 in
 * three parts (the first two of 33 bits, so k * part is exact), then Taylor polynomials through
 * r^17 and r^16, whose remainders at pi/4 are below 1e-19 (Abramowitz & Stegun 4.3.65-66);
 * then the quadrant k mod 4. Within 2 ulp of the correctly rounded values (tested). */
ALWAYS_INLINE double2 sincos_arith(double x) {
    double kq = (double)(int)(x * 0.6366197723675814 + (x >= 0.0 ? 0.5 : -0.5));
    double r = ((x - kq * 1.5707963267341256) - kq * 6.077100506303966e-11) -
               kq * 2.0222662487959506e-21;
    double r2 = r * r;
    double sp = -1.0 / 355687428096000.0; /* -1 / 17! ... (Horner in r^2) */
    sp = sp * r2 + 1.0 / 1307674368000.0;
    sp = sp * r2 - 1.0 / 6227020800.0;
    sp = sp * r2 + 1.0 / 39916800.0;
    sp = sp * r2 - 1.0 / 362880.0;
    sp = sp * r2 + 1.0 / 5040.0;
    sp = sp * r2 - 1.0 / 120.0;
    sp = sp * r2 + 1.0 / 6.0;
    double sn = r - r * r2 * sp;
    double cp = 1.0 / 20922789888000.0; /* 1 / 16! ... */
    cp = cp * r2 - 1.0 / 87178291200.0;
    cp = cp * r2 + 1.0 / 479001600.0;
    cp = cp * r2 - 1.0 / 3628800.0;
    cp = cp * r2 + 1.0 / 40320.0;
    cp = cp * r2 - 1.0 / 720.0;
    cp = cp * r2 + 1.0 / 24.0;
    cp = cp * r2 - 0.5;
    double cs = 1.0 + r2 * cp;
    int q = ((int)kq) & 3; /* two's complement: k mod 4 for negative k too */
    double sq = (q & 1) ? cs : sn, cq = (q & 1) ? sn : cs;
    return (double2)((q & 2) ? -sq : sq, ((q + 1) & 2) ? -cq : cq);
}

ALWAYS_INLINE double tan_arith(double x) {
    double2 sc = sincos_arith(x);
    return sc.x / sc.y;
}

/* geodetic_to_ecef (common.h) with sincos_arith and 1 / sqrt(1 - u), u = e^2 sin^2(lat) <=
 * 0.0067, as its binomial series sum_k C(2k, k) (u / 4)^k through u^9 (remainder < 1e-20) */
ALWAYS_INLINE double3 geodetic_to_ecef_arith(double lon, double lat, double h) {
    double2 a = sincos_arith(lat), b = sincos_arith(lon);
    double u = WGS84_E2 * a.x * a.x;
    double w = 12155.0 / 65536.0;
    w = w * u + 6435.0 / 32768.0;
    w = w * u + 429.0 / 2048.0;
    w = w * u + 231.0 / 1024.0;
    w = w * u + 63.0 / 256.0;
    w = w * u + 35.0 / 128.0;
    w = w * u + 5.0 / 16.0;
    w = w * u + 3.0 / 8.0;
    w = w * u + 0.5;
    double n = WGS84_A * (w * u + 1.0);
    return (double3)((n + h) * a.y * b.y, (n + h) * a.y * b.x, (n * (1.0 - WGS84_E2) + h) * a.x);
}

/* the line table's segment of a line and the detector table's segment of a sample: the same
 * clamped index as line_state and detector_tangents (common.h) */
ALWAYS_INLINE int line_segment(const line_table *t, double line) {
    double x = line - (double)t->first;
    return CLAMPI((int)x, 0, t->n - 2); /* truncation: x < 0 clamps to 0 as floor does */
}

ALWAYS_INLINE int detector_segment(const detector_table *d, double sample) {
    return CLAMPI((int)sample, 0, d->n - 2);
}

/* ground_tangents and its derivative in the line: the table is linear between integer lines,
 * so in a segment dS/dl and dR/dl are the differences of its two rows; with c = R^T (P - S),
 * dc/dl = dR^T (P - S) - R^T dS/dl, and for t = c_xy / -c_z, dt/dl = -(dc_xy + t dc_z) / c_z */
ALWAYS_INLINE double2 ground_tangents_dl(const line_table *t, int k, double line, double3 p,
                                         double2 *dt_dl) {
    double f = line - (double)t->first - (double)k;
    __global const double *p0 = t->pos + 3 * k;
    __global const double *r0 = t->rot + 9 * k;
    double3 ds = (double3)(p0[3] - p0[0], p0[4] - p0[1], p0[5] - p0[2]);
    double3 d = p - ((double3)(p0[0], p0[1], p0[2]) + f * ds);
    double r[9], dr[9];
    for (int i = 0; i < 9; i++) {
        dr[i] = r0[9 + i] - r0[i];
        r[i] = r0[i] + f * dr[i];
    }
    double c[3], dc[3];
    for (int i = 0; i < 3; i++) {
        c[i] = r[i] * d.x + r[3 + i] * d.y + r[6 + i] * d.z;
        dc[i] = dr[i] * d.x + dr[3 + i] * d.y + dr[6 + i] * d.z -
                (r[i] * ds.x + r[3 + i] * ds.y + r[6 + i] * ds.z);
    }
    double iz = -1.0 / c[2];
    double tx = c[0] * iz, ty = c[1] * iz;
    *dt_dl = (double2)((dc[0] + tx * dc[2]) * iz, (dc[1] + ty * dc[2]) * iz);
    return (double2)(tx, ty);
}

/* tan(a + e) from tan a and |e| < 1e-3: tan e through e^5 (the next term, 17 e^7 / 315, is
 * below 6e-23) and the addition formula (Abramowitz & Stegun 4.3.18) */
ALWAYS_INLINE double tan_near(double ta, double e) {
    double e2 = e * e;
    double te = e + e * e2 * (1.0 / 3.0 + e2 * (2.0 / 15.0));
    return (ta + te) / (1.0 - ta * te);
}

/* detector_tangents and its derivatives in line and sample: psi is linear in the sample within
 * a segment (slope q[k+1] - q[k]) plus the correction's c term, and depends on the line through
 * the correction's b term only; tan' = 1 + tan^2. Without a b term, psi = psi_k + e with psi_k
 * the angle at detector k (its correction's a + c k included) and e = f (slope + c), a fraction
 * of one detector's field of view: the tangent is tan_near of the host's tan psi_k, stored
 * after the table (rows n .. 2n - 1 of psi, orthorect.engine.inverse.DeviceTables), in place
 * of a full tangent */
ALWAYS_INLINE double2 detector_tangents_d(const detector_table *d, int k, double line,
                                          double sample, double2 *dt_dl, double2 *dt_ds) {
    double f = sample - (double)k;
    __global const double *q = d->psi + 2 * k;
    double sx = q[2] - q[0], sy = q[3] - q[1];
    double ex = f * (sx + d->cx[2]), ey = f * (sy + d->cy[2]);
    double tx, ty;
    if (d->cx[1] == 0.0 && d->cy[1] == 0.0 && ex < 1e-3 && ex > -1e-3 && ey < 1e-3 &&
        ey > -1e-3) {
        __global const double *tk = d->psi + 2 * (d->n + k);
        tx = -tan_near(tk[1], ey);
        ty = tan_near(tk[0], ex);
    } else {
        double px = q[0] + f * sx + d->cx[0] + d->cx[1] * line + d->cx[2] * sample;
        double py = q[1] + f * sy + d->cy[0] + d->cy[1] * line + d->cy[2] * sample;
        tx = -tan_arith(py);
        ty = tan_arith(px);
    }
    double gx = -(1.0 + tx * tx), gy = 1.0 + ty * ty; /* d tx / d py, d ty / d px */
    *dt_dl = (double2)(gx * d->cy[1], gy * d->cx[1]);
    *dt_ds = (double2)(gx * (sy + d->cy[2]), gy * (sx + d->cx[2]));
    return (double2)(tx, ty);
}

/* Within one line segment and one detector segment the residual is smooth (rational in the
 * line, tangents of linear angles), so a Newton step with its exact Jacobian that ends in the
 * segments it started from lands within C d^2 of the root; measured on a ZY-3 tile with starts
 * 0.01-1.4 px off, C ~ 1e-9 / px (6e-10 px after a 0.4 px step, the rounding floor). A step
 * across a segment's end does not (the Jacobian changes there: one step off by 4e-6 d on that
 * tile, up to 5e-4 d on the test scenes), so it iterates on to the step tolerance. Steps below
 * this accept in-segment (tests/test_exact_newton.py). */
#define NEWTON_SEGMENT_STEP 0.05

/* inverse_newton with the analytic Jacobian: one line state and one pair of detector tangents
 * per iteration; from the grid's coordinates (off by < 0.01 px), one iteration */
ALWAYS_INLINE double2 inverse_newton_fast(const line_table *lt, const detector_table *dt,
                                          double3 p, double line, double sample, double tol,
                                          int max_iter, double limit) {
    for (int it = 0; it < max_iter; it++) {
        int kl = line_segment(lt, line), kd = detector_segment(dt, sample);
        double2 gl, dl_, ds_;
        double2 f0 = ground_tangents_dl(lt, kl, line, p, &gl) -
                     detector_tangents_d(dt, kd, line, sample, &dl_, &ds_);
        double2 fl = gl - dl_, fs = -ds_;
        double det = fl.x * fs.y - fs.x * fl.y;
        double dl = -(fs.y * f0.x - fs.x * f0.y) / det;
        double dsm = -(fl.x * f0.y - fl.y * f0.x) / det;
        if (!(IS_FINITE(dl) && IS_FINITE(dsm))) return (double2)(NAN, NAN);
        dl = CLAMPI(dl, -limit, limit);
        dsm = CLAMPI(dsm, -limit, limit);
        line += dl;
        sample += dsm;
        double al = dl < 0.0 ? -dl : dl, as = dsm < 0.0 ? -dsm : dsm;
        if (al < tol && as < tol) return (double2)(line, sample);
        if (al < NEWTON_SEGMENT_STEP && as < NEWTON_SEGMENT_STEP &&
            line_segment(lt, line) == kl && detector_segment(dt, sample) == kd)
            return (double2)(line, sample);
    }
    return (double2)(NAN, NAN);
}

/* inverse_newton_fast from (l0, s0), or from the affine guess where they are not finite */
ALWAYS_INLINE double2 inverse_fast_from(const line_table *lt, const detector_table *dt,
                                        __constant const double *guess, double3 p, double l0,
                                        double s0, double tol, int max_iter, double limit) {
    if (!(IS_FINITE(l0) && IS_FINITE(s0))) {
        double2 a = affine_start(guess, p);
        l0 = a.x;
        s0 = a.y;
    }
    return inverse_newton_fast(lt, dt, p, l0, s0, tol, max_iter, limit);
}

/* ECEF points (n x 3) -> (line, sample) (n x 2). fast = 0: inverse_newton from the affine
 * guess (the grid nodes); fast = 1: inverse_newton_fast, from start (n x 2) when has_start and
 * finite there, else from the affine guess (what ortho_exact does per pixel; for the tests) */
__kernel void inverse_points(__global const double *xyz, __global double *out, int n,
                             __global const double *start, int has_start, int fast,
                             TABLE_ARGS) {
    int i = get_global_id(0);
    if (i >= n) return;
    TABLE_SETUP
    double3 p = (double3)(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
    double2 ls = (double2)(NAN, NAN);
    if (isfinite(p.x)) {
        if (fast) {
            double l0 = has_start ? start[2 * i] : NAN, s0 = has_start ? start[2 * i + 1] : NAN;
            ls = inverse_fast_from(&lt, &dt, guess, p, l0, s0, tol, max_iter, limit);
        } else {
            ls = inverse_exact(&lt, &dt, guess, p, tol, max_iter, limit);
        }
    }
    out[2 * i] = ls.x;
    out[2 * i + 1] = ls.y;
}

/* the polynomial functions of the fast Newton at n points, for the tests against numpy:
 * x -> (sin, cos, tan) (n x 3), and (lon, lat, h) (radians, metres) -> ECEF (n x 3) */
__kernel void trig_arith_points(__global const double *x, __global double *out, int n) {
    int i = get_global_id(0);
    if (i >= n) return;
    double2 sc = sincos_arith(x[i]);
    out[3 * i] = sc.x;
    out[3 * i + 1] = sc.y;
    out[3 * i + 2] = tan_arith(x[i]);
}

__kernel void ecef_arith_points(__global const double *llh, __global double *out, int n) {
    int i = get_global_id(0);
    if (i >= n) return;
    double3 p = geodetic_to_ecef_arith(llh[3 * i], llh[3 * i + 1], llh[3 * i + 2]);
    out[3 * i] = p.x;
    out[3 * i + 1] = p.y;
    out[3 * i + 2] = p.z;
}
