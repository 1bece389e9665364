/* Exact inverse location (ground -> image) on the line + detector tables.
 * numpy twin: orthorect.model.locate.image_from_ground on orthorect.model.tables.TableModel;
 * host wrapper: orthorect.engine.inverse.
 * Newton on the two tangent residuals with a forward-difference 2x2 Jacobian (step 1e-3 px),
 * started from the scene's affine guess [x - c, y - c, z - c, 1] -> (line, sample). */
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

/* from the scene's affine guess [x - c, y - c, z - c, 1] -> (line, sample) */
inline double2 inverse_exact(const line_table *lt, const detector_table *dt,
                             __constant const double *guess, double3 p, double tol,
                             int max_iter, double limit) {
    double3 c = (double3)(guess[0], guess[1], guess[2]);
    double3 d = p - c;
    double line = d.x * guess[3] + d.y * guess[5] + d.z * guess[7] + guess[9];
    double sample = d.x * guess[4] + d.y * guess[6] + d.z * guess[8] + guess[10];
    return inverse_newton(lt, dt, p, line, sample, tol, max_iter, limit);
}

/* ECEF points (n x 3) -> (line, sample) (n x 2) */
__kernel void inverse_points(__global const double *xyz, __global double *out, int n,
                             TABLE_ARGS) {
    int i = get_global_id(0);
    if (i >= n) return;
    TABLE_SETUP
    double3 p = (double3)(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
    double2 ls = (double2)(NAN, NAN);
    if (isfinite(p.x)) ls = inverse_exact(&lt, &dt, guess, p, tol, max_iter, limit);
    out[2 * i] = ls.x;
    out[2 * i + 1] = ls.y;
}
