/* Exact inverse location (ground -> image) on the line + detector tables.
 * numpy twin: orthorect.model.locate.image_from_ground on orthorect.model.tables.TableModel.
 * Newton on the two tangent residuals with a forward-difference 2x2 Jacobian (step 1e-3 px),
 * started from the scene's affine guess [x - c, y - c, z - c, 1] -> (line, sample). */
#include "common.h"

inline double2 inverse_residual(const line_table *lt, const detector_table *dt, double line,
                                double sample, double3 p) {
    return ground_tangents(lt, line, p) - detector_tangents(dt, line, sample);
}

/* returns (line, sample); NaN when Newton did not converge */
inline double2 inverse_exact(const line_table *lt, const detector_table *dt,
                             __constant const double *guess, double3 p, double tol,
                             int max_iter, double limit) {
    double3 c = (double3)(guess[0], guess[1], guess[2]);
    double3 d = p - c;
    double line = d.x * guess[3] + d.y * guess[5] + d.z * guess[7] + guess[9];
    double sample = d.x * guess[4] + d.y * guess[6] + d.z * guess[8] + guess[10];
    const double eps = 1e-3;
    for (int it = 0; it < max_iter; it++) {
        double2 f0 = inverse_residual(lt, dt, line, sample, p);
        double2 fl = (inverse_residual(lt, dt, line + eps, sample, p) - f0) / eps;
        double2 fs = (inverse_residual(lt, dt, line, sample + eps, p) - f0) / eps;
        double det = fl.x * fs.y - fs.x * fl.y;
        double dl = -(fs.y * f0.x - fs.x * f0.y) / det;
        double ds = -(fl.x * f0.y - fl.y * f0.x) / det;
        if (!isfinite(dl) || !isfinite(ds)) return (double2)(NAN, NAN);
        dl = clamp(dl, -limit, limit);
        ds = clamp(ds, -limit, limit);
        line += dl;
        sample += ds;
        if (fabs(dl) < tol && fabs(ds) < tol) return (double2)(line, sample);
    }
    return (double2)(NAN, NAN);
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
