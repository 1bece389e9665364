/* DEM-aware ray intersection (image -> ground) on the line + detector tables.
 * numpy twin: orthorect.model.locate.intersect_rays / intersect_dem on a TableModel;
 * host wrapper: orthorect.engine.ray.
 *
 * One work-item per image point. The ray S(l) + m v, v = R(l) u(l, s) / |R(l) u(l, s)|, is
 * started where it crosses the geodetic height h_max + 1 and ends where it crosses h_min - 1
 * (eq. 11 on the ellipsoid inflated by h, then Newton on the geodetic height). Between them a
 * SAFE march: from a point whose height above the DEM is d the step is
 * max(d / rate, min_step) with rate = 1.05 (cos theta + G sin theta) (theta the ray's
 * angle from the vertical at the start, G the steepest DEM slope), one cell where the DEM has
 * no height; the first step that ends at or below the surface brackets the crossing, which is
 * bisected to hit_tol metres along the ray. No crossing -> NaN.
 *
 * The DEM window is float32, ellipsoidal heights (the geoid already added on the host), NaN
 * for nodata, on a lon/lat grid in degrees: cell (r, c) has its centre at
 * lon = lon0 + (c + 0.5) dlon, lat = lat0 + (r + 0.5) dlat (GDAL geotransform a, c, e, f).
 * It is sampled with dem_bilinear (dem.cl, which program_source() places before this file). */
#include "common.h"

/* ECEF -> geodetic (lon, lat radians, h metres): common.h's ecef_to_geodetic (Bowring's start,
 * three refinements) with the same arithmetic rearranged: sin/cos of the parametric latitude
 * from its tangent's two terms instead of atan2 + sin + cos, and cubes by multiplication
 * instead of pown. The same result to rounding (measured 4e-9 m from it and from ERFA; the
 * tests hold both to 1e-6 m of ERFA), ~6x faster on PoCL, where common.h's eight pown and
 * twelve trigonometric calls per point dominated the march. */
inline double3 ray_ecef_to_geodetic(double3 p) {
    const double ep2 = WGS84_E2 / (1.0 - WGS84_E2);
    double lon = atan2(p.y, p.x);
    double r = sqrt(p.x * p.x + p.y * p.y);
    double by = p.z * WGS84_A, bx = r * WGS84_B; /* tan beta = by / bx */
    double ny = 0.0, nx = 0.0;                   /* tan lat = ny / nx */
    for (int i = 0; i < 4; i++) {
        double k = 1.0 / sqrt(bx * bx + by * by);
        double sb = by * k, cb = bx * k;
        ny = p.z + ep2 * WGS84_B * (sb * sb * sb);
        nx = r - WGS84_E2 * WGS84_A * (cb * cb * cb);
        by = (1.0 - WGS84_F) * ny; /* tan beta = (1 - f) tan lat */
        bx = nx;
    }
    double lat = atan2(ny, nx);
    double k = 1.0 / sqrt(nx * nx + ny * ny);
    double sl = ny * k, cl = nx * k;
    double h = r * cl + p.z * sl - WGS84_A * sqrt(1.0 - WGS84_E2 * sl * sl);
    return (double3)(lon, lat, h);
}

/* unit ellipsoid normal at geodetic lon, lat (radians) */
inline double3 ray_up(double lon, double lat) {
    double cl = cos(lat);
    return (double3)(cl * cos(lon), cl * sin(lon), sin(lat));
}

/* scale m where S + m v meets the ellipsoid (a + h, b + h), the nearer root (seed 000 eq. 11);
 * NaN where the ray misses it. Same operation order as locate.ellipsoid_scale. */
inline double ray_ellipsoid_scale(double3 s, double3 v, double h) {
    double a2 = (WGS84_A + h) * (WGS84_A + h), b2 = (WGS84_B + h) * (WGS84_B + h);
    double qa = (v.x * v.x + v.y * v.y) / a2 + v.z * v.z / b2;
    double qb = (s.x * v.x + s.y * v.y) / a2 + s.z * v.z / b2;
    double qc = (s.x * s.x + s.y * s.y) / a2 + s.z * s.z / b2 - 1.0;
    double disc = qb * qb - qa * qc;
    if (!(disc >= 0.0)) return NAN;
    return (-qb - sqrt(disc)) / qa;
}

/* scale m of the ray's point at geodetic height h (to tol m): locate.ray_at_height */
inline double ray_scale_at_height(double3 s, double3 v, double h, double tol, int max_iter) {
    double m = ray_ellipsoid_scale(s, v, h);
    for (int it = 0; it < max_iter; it++) {
        double3 g = ray_ecef_to_geodetic(s + m * v);
        double err = h - g.z;
        if (!(fabs(err) > tol)) break;
        m += err / dot(v, ray_up(g.x, g.y));
    }
    return m;
}

/* height of the ray above the DEM at scale m; NaN outside the DEM or next to nodata */
inline double ray_excess(double3 s, double3 v, double m, __global const float *dem, int rows,
                         int cols, double lon0, double dlon, double lat0, double dlat) {
    double3 g = ray_ecef_to_geodetic(s + m * v);
    double col = (g.x / DEG2RAD - lon0) / dlon - 0.5;
    double row = (g.y / DEG2RAD - lat0) / dlat - 0.5;
    return g.z - dem_bilinear(dem, rows, cols, row, col);
}

#define RAY_DEM_WINDOW dem, rows, cols, lon0, dlon, lat0, dlat

/* first crossing of the ray with the DEM surface, ECEF; NaN where it misses */
inline double3 ray_intersect(double3 s, double3 v, __global const float *dem, int rows,
                             int cols, double lon0, double dlon, double lat0, double dlat,
                             double h_min, double h_max, double max_slope, double cell_m,
                             double hit_tol, double min_step, int march_max_iter) {
    const double3 miss = (double3)(NAN, NAN, NAN);
    double m_top = ray_scale_at_height(s, v, h_max + 1.0, 0.01, 10);
    double m_bot = ray_scale_at_height(s, v, h_min - 1.0, 0.01, 10);
    if (!(isfinite(m_top) && isfinite(m_bot))) return miss;

    double3 g = ray_ecef_to_geodetic(s + m_top * v);
    double cos_t = clamp(-dot(v, ray_up(g.x, g.y)), 0.0, 1.0);
    double sin_t = sqrt(1.0 - cos_t * cos_t);
    double rate = 1.05 * (cos_t + max_slope * sin_t) + 1e-9; /* 5 % for curvature, cells */

    double m = m_top;
    double d = ray_excess(s, v, m, RAY_DEM_WINDOW);
    double lo = NAN, hi = NAN;
    for (int it = 0; it < march_max_iter; it++) {
        double step = isfinite(d) ? fmax(d / rate, min_step) : cell_m;
        double m_new = m + step;
        double d_new = ray_excess(s, v, m_new, RAY_DEM_WINDOW);
        /* as the reference: d_new NaN (outside the window, nodata) is no crossing, but one may
         * follow a NaN d: a ray entering the window's side below the surface then ends on
         * the window's edge (the bisection takes NaN as "not above") */
        if (d_new <= 0.0) {
            lo = m;
            hi = m_new;
            break;
        }
        m = m_new;
        d = d_new;
        if (!(m_new <= m_bot)) break;
    }
    if (!isfinite(lo)) return miss;
    /* bisection keeps the first crossing bracketed (64 halvings reach any tol) */
    for (int it = 0; it < 64 && hi - lo > hit_tol; it++) {
        double mid = 0.5 * (lo + hi);
        if (ray_excess(s, v, mid, RAY_DEM_WINDOW) > 0.0)
            lo = mid;
        else
            hi = mid;
    }
    return s + (0.5 * (lo + hi)) * v;
}

/* image points (n x 2: line, sample) -> ECEF (n x 3) on the DEM; NaN where the ray misses */
__kernel void ray_dem(__global const double *pts, __global double *out, int n, TABLE_ARGS,
                      __global const float *dem, int rows, int cols, double lon0, double dlon,
                      double lat0, double dlat, double h_min, double h_max, double max_slope,
                      double cell_m, double hit_tol, double min_step, int march_max_iter) {
    int i = get_global_id(0);
    if (i >= n) return;
    TABLE_SETUP
    double line = pts[2 * i], sample = pts[2 * i + 1];
    double3 p = (double3)(NAN, NAN, NAN);
    if (isfinite(line) && isfinite(sample)) {
        double3 s;
        double r[9];
        line_state(&lt, line, &s, r);
        double2 t = detector_tangents(&dt, line, sample);
        double3 u = (double3)(t.x, t.y, -1.0); /* normalised together with v below */
        double3 v = (double3)(r[0] * u.x + r[1] * u.y + r[2] * u.z,
                              r[3] * u.x + r[4] * u.y + r[5] * u.z,
                              r[6] * u.x + r[7] * u.y + r[8] * u.z);
        v = v / sqrt(dot(v, v));
        p = ray_intersect(s, v, RAY_DEM_WINDOW, h_min, h_max, max_slope, cell_m, hit_tol,
                          min_step, march_max_iter);
    }
    out[3 * i] = p.x;
    out[3 * i + 1] = p.y;
    out[3 * i + 2] = p.z;
}

#undef RAY_DEM_WINDOW

/* ECEF (n x 3) -> geodetic (n x 3: lon, lat radians, h metres) with ray_ecef_to_geodetic, or
 * with common.h's ecef_to_geodetic when use_common, so the tests can check both against ERFA */
__kernel void ray_geodetic(__global const double *xyz, __global double *out, int n,
                           int use_common) {
    int i = get_global_id(0);
    if (i >= n) return;
    double3 p = (double3)(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
    double3 g = use_common ? ecef_to_geodetic(p) : ray_ecef_to_geodetic(p);
    out[3 * i] = g.x;
    out[3 * i + 1] = g.y;
    out[3 * i + 2] = g.z;
}
