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
 * bisected to hit_tol metres along the ray. No crossing -> NaN. (method 0 of ray_dem)
 *
 * method 1 (the default of the host, the simulator's renderer): the MAX-HEIGHT PYRAMID march
 * further down (ray_intersect_pyramid), the same first crossing without a step size; the safe
 * march takes the rays it does not model. The numpy twin stays the safe march: the tests
 * compare the two on sampled rays of natural, city and off-nadir scenes.
 *
 * The DEM window is float32, ellipsoidal heights (the geoid already added on the host), NaN
 * for nodata, on a lon/lat grid in degrees: cell (r, c) has its centre at
 * lon = lon0 + (c + 0.5) dlon, lat = lat0 + (r + 0.5) dlat (GDAL geotransform a, c, e, f).
 * It is sampled with dem_bilinear (dem.cl, which program_source() places before this file). */
#include "common.h"

/* ECEF -> geodetic (lon, lat radians, h metres): common.h's ecef_to_geodetic (Bowring's start,
 * refinements: two here, see below) with the same arithmetic rearranged: sin/cos of the parametric latitude
 * from its tangent's two terms instead of atan2 + sin + cos, and cubes by multiplication
 * instead of pown. The same result to rounding (measured 4e-9 m from it and from ERFA; the
 * tests hold both to 1e-6 m of ERFA), ~6x faster on PoCL, where common.h's eight pown and
 * twelve trigonometric calls per point dominated the march. ray_bowring: the iteration, its
 * latitude's tangent terms (nx, ny: lat = atan2(ny, nx)) and h; ray_ecef_to_geodetic adds the
 * two atan2. */
inline double3 ray_bowring(double3 p) {
    const double ep2 = WGS84_E2 / (1.0 - WGS84_E2);
    double r = sqrt(p.x * p.x + p.y * p.y);
    double by = p.z * WGS84_A, bx = r * WGS84_B; /* tan beta = by / bx */
    double ny = 0.0, nx = 0.0;                   /* tan lat = ny / nx */
    /* two refinements: Bowring's iteration converges cubically; measured from -500 m to 12 km
     * at all latitudes against ERFA's gd2gc: 1.3e-6 m after one, 1.4e-9 m (rounding) after
     * two, the same after four (the previous count, 15 % more of a ray's time) */
    for (int i = 0; i < 2; i++) {
        double k = 1.0 / sqrt(bx * bx + by * by);
        double sb = by * k, cb = bx * k;
        ny = p.z + ep2 * WGS84_B * (sb * sb * sb);
        nx = r - WGS84_E2 * WGS84_A * (cb * cb * cb);
        by = (1.0 - WGS84_F) * ny; /* tan beta = (1 - f) tan lat */
        bx = nx;
    }
    double k = 1.0 / sqrt(nx * nx + ny * ny);
    double sl = ny * k, cl = nx * k;
    double h = r * cl + p.z * sl - WGS84_A * sqrt(1.0 - WGS84_E2 * sl * sl);
    return (double3)(nx, ny, h); /* lat = atan2(ny, nx) */
}

inline double3 ray_ecef_to_geodetic(double3 p) {
    double3 b = ray_bowring(p);
    return (double3)(atan2(p.y, p.x), atan2(b.y, b.x), b.z);
}

/* atan2(y, x) for a small angle (|y / x| < 1e-2, x > 0) by its series (error < t^9 / 9, 1e-19
 * rad), atan2 itself otherwise: PoCL's atan2 is 2/3 of a conversion's cost */
inline double ray_small_atan2(double y, double x) {
    double t = y / x;
    if (!(x > 0.0 && t > -1e-2 && t < 1e-2)) return atan2(y, x);
    double t2 = t * t;
    return t * (1.0 - t2 * (1.0 / 3.0 - t2 * (0.2 - t2 * (1.0 / 7.0))));
}

/* ray_ecef_to_geodetic of p, whose Bowring terms are b = ray_bowring(p), near a point q whose
 * conversion is g (lon, lat) with Bowring terms bq: lon and lat as g's plus the small angles
 * between them (only the directions of (q.x, q.y) and (bq.x, bq.y) count) */
inline double3 ray_geodetic_from(double3 p, double3 b, double3 q, double3 bq, double3 g) {
    double dlon = ray_small_atan2(q.x * p.y - q.y * p.x, q.x * p.x + q.y * p.y);
    double dlat = ray_small_atan2(b.y * bq.x - b.x * bq.y, b.x * bq.x + b.y * bq.y);
    return (double3)(g.x + dlon, g.y + dlat, b.z);
}

inline double3 ray_geodetic_near(double3 p, double3 q, double3 bq, double3 g) {
    return ray_geodetic_from(p, ray_bowring(p), q, bq, g);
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

/* ---- the max-height pyramid march (Tevs, Ihrke & Seidel, "Maximum mipmaps for fast, accurate
 * and scalable dynamic height field rendering", I3D 2008), first-hit exact, no step size ----
 *
 * The ray between m_top (the ellipsoid inflated by h_max + 2, eq. 11) and m_bot (h_min - 2) is
 * parametrised by t in [0, 1], m = m_top + t span. Its DEM cell coordinates (row, col) and
 * geodetic height are smooth in t; they are taken as the QUADRATICS through their exact values
 * at t = 0, 1/2, 1 (three ECEF -> geodetic conversions per ray instead of one per step). The
 * cubic terms left out are ~span^3 sin^2(theta) / (R^2) x 0.01 m: 1e-6 m for a 2 km span;
 * the result is checked and refined with the exact excess at the end (one conversion, a
 * Newton step), and anything larger than 1 mm there hands the ray to the safe march.
 *
 * The traversal follows the chord (the straight line between the t = 0 and t = 1 values); the
 * quadratic departs from it by at most |q2| / 4: mr cells across, mh metres in height. The
 * height decreases with t, so over a block of quads the ray is lowest where it leaves the
 * block: when that height minus mh is above the block's bound, no point of the block's
 * stretch of ray can touch the surface -> jump to the block's exit and climb a level; otherwise
 * descend. The bounds are those of a DILATED DEM (dmax[i][j]: the largest of cells
 * i-1..i+2 x j-1..j+2, the corners of quad (i, j)'s 3 x 3 neighbourhood), so a curve mr < 1/2
 * cell off the chord is still covered; levels >= 1 are engine.occlusion.max_pyramid of dmax.
 * In a level-0 quad the excess (ray height minus the bilinear DEM on the quadratic curve) at
 * the quad's exit decides: a sign change brackets the first crossing, solved by Illinois
 * regula falsi; with no sign change, the chord's excess over the quad (a bilinear patch minus
 * a line: a quadratic in t, as in occlusion.cl) locates the one place where a ray grazing a
 * ridge could dip below and back up within the quad, and the excess there decides. What this
 * path does not model -- the ray leaving the window, NaN heights, margins over 1/2 cell, the
 * iteration cap, a rising ray -- returns "not solved": the safe march takes that ray. */

#define RAY_PYR_MAX_ITER 100000
/* min / max / abs without library calls (PoCL leaves fmin, fmax, fabs as calls: occlusion.cl) */
#define RAY_MIN(a, b) ((a) < (b) ? (a) : (b))
#define RAY_MAX(a, b) ((a) > (b) ? (a) : (b))
#define RAY_ABS(a) ((a) < 0.0 ? -(a) : (a))

typedef struct {
    double r0, r1, r2, c0, c1, c2, h0, h1, h2;
} ray_curve;

/* excess of the ray over the bilinear DEM at t on the quadratic curve */
inline double ray_curve_excess(const ray_curve *q, double t, __global const float *dem,
                               int rows, int cols) {
    double r = q->r0 + (q->r1 + q->r2 * t) * t, c = q->c0 + (q->c1 + q->c2 * t) * t;
    return q->h0 + (q->h1 + q->h2 * t) * t - dem_bilinear(dem, rows, cols, r, c);
}

/* root in (lo, hi) of the curve's excess, E(lo) = elo > 0 >= E(hi) = ehi: Illinois regula
 * falsi (both ends move, superlinear) to 1e-9 of t or |E| < 1e-9 m */
inline double ray_curve_root(const ray_curve *q, __global const float *dem, int rows, int cols,
                             double lo, double elo, double hi, double ehi) {
    int side = 0;
    for (int it = 0; it < 80 && hi - lo > 1e-9; it++) {
        double t = (lo * ehi - hi * elo) / (ehi - elo);
        if (!(t > lo && t < hi)) t = 0.5 * (lo + hi);
        double e = ray_curve_excess(q, t, dem, rows, cols);
        if (RAY_ABS(e) < 1e-9) return t;
        if (e > 0.0) {
            lo = t;
            elo = e;
            if (side == 1) ehi *= 0.5;
            side = 1;
        } else {
            if (!(e < 0.0)) return t; /* NaN: left to the caller's exact check */
            hi = t;
            ehi = e;
            if (side == -1) elo *= 0.5;
            side = -1;
        }
    }
    return 0.5 * (lo + hi);
}

/* the first t' > t where f(t') = f0 + f1 t' + f2 t'^2 (a cell coordinate of the curve, in
 * quad k at t) reaches k or k + 1: the smallest root above t of the two quadratics (stable
 * roots); 2 (past the ray's end) where it reaches neither */
inline double ray_quad_exit(double f0, double f1, double f2, double t, int k) {
    double best = 2.0;
    for (int j = 0; j < 2; j++) {
        double c = f0 - (double)(k + j);
        double x1 = 2.0, x2 = 2.0;
        if (RAY_ABS(f2) <= 1e-14 * RAY_ABS(f1)) {
            if (f1 != 0.0) x1 = -c / f1;
        } else {
            double disc = f1 * f1 - 4.0 * f2 * c;
            if (disc >= 0.0) {
                double sq = sqrt(disc);
                double qq = -0.5 * (f1 + (f1 < 0.0 ? -sq : sq));
                x1 = qq / f2;
                if (qq != 0.0) x2 = c / qq;
            }
        }
        if (x1 > t && x1 < best) best = x1;
        if (x2 > t && x2 < best) best = x2;
    }
    return best;
}

/* the first crossing (ECEF; *geo its lon, lat radians, h) by the pyramid march; *ok = 0: not
 * solved here (the caller takes the safe march) */
inline double3 ray_intersect_pyramid(double3 s, double3 v, __global const float *dem, int rows,
                                     int cols, double lon0, double dlon, double lat0,
                                     double dlat, double h_min, double h_max,
                                     __global const float *dmax, __global const float *pyr,
                                     __constant int *lv, int levels, double3 ref_q,
                                     double3 ref_b, double3 ref_g, double3 *geo, int *ok) {
    const double3 miss = (double3)(NAN, NAN, NAN);
    *ok = 0;
    double m_top = ray_ellipsoid_scale(s, v, h_max + 2.0);
    double m_bot = ray_ellipsoid_scale(s, v, h_min - 2.0);
    const double span = m_bot - m_top;
    if (!(span > 0.0 && span < 20000.0)) return miss;
    /* the middle point as angles from the DEM's centre (ref_*: its direction (cos, sin) of
     * lon and of lat, and lon, lat; no atan2: 10 % of a ray's time, measured), the ends (and
     * the hit) as angles from the middle point */
    const double3 pm = s + (m_top + 0.5 * span) * v;
    const double3 bm = ray_bowring(pm);
    const double3 gm = ray_geodetic_from(pm, bm, ref_q, ref_b, ref_g);
    double3 ga = ray_geodetic_near(s + m_top * v, pm, bm, gm);
    double3 gb = ray_geodetic_near(s + m_bot * v, pm, bm, gm);
    if (!(ga.z > h_max + 0.5 && gb.z < h_min - 0.5)) return miss;
    double ra = (ga.y / DEG2RAD - lat0) / dlat - 0.5, ca = (ga.x / DEG2RAD - lon0) / dlon - 0.5;
    double rb = (gb.y / DEG2RAD - lat0) / dlat - 0.5, cb = (gb.x / DEG2RAD - lon0) / dlon - 0.5;
    double rm = (gm.y / DEG2RAD - lat0) / dlat - 0.5, cm = (gm.x / DEG2RAD - lon0) / dlon - 0.5;
    const double r_last = rows - 1, c_last = cols - 1;
    if (!(ra >= 0.0 && ca >= 0.0 && ra <= r_last && ca <= c_last && rb >= 0.0 && cb >= 0.0 &&
          rb <= r_last && cb <= c_last))
        return miss; /* leaves the window: the safe march */
    ray_curve q;
    q.r0 = ra, q.c0 = ca, q.h0 = ga.z;
    q.r2 = 2.0 * (ra + rb - 2.0 * rm), q.c2 = 2.0 * (ca + cb - 2.0 * cm);
    q.h2 = 2.0 * (ga.z + gb.z - 2.0 * gm.z);
    q.r1 = rb - ra - q.r2, q.c1 = cb - ca - q.c2, q.h1 = gb.z - ga.z - q.h2;
    const double ur = rb - ra, uc = cb - ca, uh = gb.z - ga.z; /* the chord */
    const double mr = 0.25 * RAY_MAX(RAY_ABS(q.r2), RAY_ABS(q.c2)) + 1e-6;
    const double mh = 0.25 * RAY_ABS(q.h2) + 1e-4;
    if (!(mr < 0.5 && q.h1 < 0.0 && q.h1 + 2.0 * q.h2 < 0.0)) return miss; /* descends */
    const double iur = ur != 0.0 ? 1.0 / ur : 0.0, iuc = uc != 0.0 ? 1.0 / uc : 0.0;
    const double umax = RAY_MAX(RAY_ABS(ur), RAY_ABS(uc));
    const double nudge = umax > 0.0 ? 1e-9 / umax : 0.0;
    double t = 0.0, e_a = ray_curve_excess(&q, 0.0, dem, rows, cols);
    if (!(e_a > 0.0)) return miss;
    double t_hit = NAN;
    /* the march starts one level under the lowest whose block holds the chord's two end
     * quads (L = the bit length of their indices' xor): from the top it would descend to
     * there, each block above holding the whole chord, which ends under every bound (at
     * h_min - 2), the same path after (measured, 2000^2 natural nadir scene: 11.9 -> 2.8
     * steps a ray on average) */
    int level = levels - 1;
    {
        int ar = CLAMPI(FLOOR_NONNEG(ra), 0, rows - 2), ac = CLAMPI(FLOOR_NONNEG(ca), 0, cols - 2);
        int br = CLAMPI(FLOOR_NONNEG(rb), 0, rows - 2), bc = CLAMPI(FLOOR_NONNEG(cb), 0, cols - 2);
        uint x = (uint)((ar ^ br) | (ac ^ bc));
        int fit = x ? 32 - (int)clz(x) : 0; /* the lowest level holding both in one block */
        level = RAY_MIN(level, RAY_MAX(fit - 1, 0));
    }
    for (int it = 0; it < RAY_PYR_MAX_ITER; it++) {
        if (!(t < 1.0)) return miss; /* no crossing above h_min - 2: cannot be, safe march */
        double r = ra + ur * t, c = ca + uc * t;
        if (!(r >= 0.0 && c >= 0.0 && r <= r_last && c <= c_last)) return miss;
        int qr = CLAMPI(FLOOR_NONNEG(r), 0, rows - 2), qc = CLAMPI(FLOOR_NONNEG(c), 0, cols - 2);
        int br = qr >> level, bc = qc >> level;
        double bound = level > 0 ? pyramid_bound(pyr, lv, level, br, bc)
                                 : (double)dmax[qr * cols + qc];
        double t_out = pyramid_block_exit(ra, ca, ur, uc, iur, iuc, br, bc, level, r_last,
                                          c_last, t, 1.0);
        if (ga.z + uh * t_out - mh > bound) { /* the whole block's stretch is above it */
            t = t_out + nudge;
            if (level < levels - 1) level++;
            continue;
        }
        if (level > 0) {
            level--;
            continue;
        }
        /* a level-0 quad, solved on the CURVE (the chord only chose it: where the chord and
         * the curve cross a quad border at different t, the excess has its kink between them,
         * and a ray grazing a ridge there dips below it): the curve's quad at t, the t where
         * the curve leaves it, the excess at both ends */
        double rt = q.r0 + (q.r1 + q.r2 * t) * t, ct = q.c0 + (q.c1 + q.c2 * t) * t;
        if (!(rt >= 0.0 && ct >= 0.0 && rt <= r_last && ct <= c_last)) return miss;
        int kr = CLAMPI(FLOOR_NONNEG(rt), 0, rows - 2), kc = CLAMPI(FLOOR_NONNEG(ct), 0, cols - 2);
        double t_end = RAY_MIN(ray_quad_exit(q.r0, q.r1, q.r2, t, kr), 1.0);
        t_end = RAY_MIN(t_end, ray_quad_exit(q.c0, q.c1, q.c2, t, kc));
        e_a = ray_curve_excess(&q, t, dem, rows, cols);
        if (!(e_a > 0.0)) return miss; /* below after a skip: cannot be, safe march */
        double e_b = ray_curve_excess(&q, t_end, dem, rows, cols);
        if (!IS_NUM(e_b)) return miss;
        if (e_b <= 0.0) {
            t_hit = ray_curve_root(&q, dem, rows, cols, t, e_a, t_end, e_b);
            break;
        }
        /* both ends above: a dip inside? Along the curve's chord over this quad (it departs
         * from the curve by q2 dt^2 / 4) the excess is A tau^2 + B tau + C, tau = t' - t
         * (occlusion.cl's quadratic, with the signs of ray minus surface), lowest at its vertex
         * when A > 0; the excess on the curve there decides */
        double w = t_end - t;
        if (w > 0.0) {
            __global const float *p = dem + kr * cols + kc;
            double z00 = p[0], z01 = p[1], z10 = p[cols], z11 = p[cols + 1];
            double ar = rt - kr, ac = ct - kc;
            double h_t = q.h0 + (q.h1 + q.h2 * t) * t;
            double lr = (q.r0 + (q.r1 + q.r2 * t_end) * t_end - rt) / w;
            double lc = (q.c0 + (q.c1 + q.c2 * t_end) * t_end - ct) / w;
            double lh = (q.h0 + (q.h1 + q.h2 * t_end) * t_end - h_t) / w;
            double dc = z01 - z00, dr = z10 - z00, dx = z00 - z01 - z10 + z11;
            double qa = -dx * lr * lc;
            if (qa > 0.0) {
                double qb = lh - (dc * lc + dr * lr + dx * (ar * lc + ac * lr));
                double tv = -qb / (2.0 * qa);
                if (tv > 0.0 && tv < w) {
                    double qc0 = h_t - (z00 + dc * ac + dr * ar + dx * ar * ac);
                    double fv = (qa * tv + qb) * tv + qc0;
                    double g = RAY_ABS(dr) + RAY_ABS(dc) + 2.0 * RAY_ABS(dx);
                    double slack = 1e-4 + 0.25 * w * w *
                        (RAY_ABS(q.h2) + (RAY_ABS(q.r2) + RAY_ABS(q.c2)) * g);
                    if (fv <= slack) {
                        double e_v = ray_curve_excess(&q, t + tv, dem, rows, cols);
                        if (!IS_NUM(e_v)) return miss;
                        if (e_v <= 0.0) {
                            t_hit = ray_curve_root(&q, dem, rows, cols, t, e_a, t + tv, e_v);
                            break;
                        }
                    }
                }
            }
        }
        t = RAY_MAX(t_end, t) + nudge;
    }
    if (!IS_NUM(t_hit)) return miss;
    /* the exact excess there, one Newton step on it with the curve's slope */
    double m = m_top + t_hit * span;
    double3 g = ray_geodetic_near(s + m * v, pm, bm, gm);
    double e = g.z - dem_bilinear(dem, rows, cols, (g.y / DEG2RAD - lat0) / dlat - 0.5,
                                  (g.x / DEG2RAD - lon0) / dlon - 0.5);
    if (!(RAY_ABS(e) < 1e-3)) return miss;
    const double dt = 1e-7;
    double slope = (ray_curve_excess(&q, RAY_MIN(t_hit + dt, 1.0), dem, rows, cols) -
                    ray_curve_excess(&q, RAY_MAX(t_hit - dt, 0.0), dem, rows, cols)) /
                   ((RAY_MIN(t_hit + dt, 1.0) - RAY_MAX(t_hit - dt, 0.0)) * span);
    double dm = slope < -0.05 ? RAY_MAX(RAY_MIN(-e / slope, 1e-3), -1e-3) : 0.0;
    if (!IS_NUM(dm)) dm = 0.0;
    /* lon, lat, h follow the curve's derivatives over dm (1e-12 m of second-order error) */
    double tt = dm / span;
    *geo = (double3)(g.x + tt * (q.c1 + 2.0 * q.c2 * t_hit) * dlon * DEG2RAD,
                     g.y + tt * (q.r1 + 2.0 * q.r2 * t_hit) * dlat * DEG2RAD,
                     g.z + tt * (q.h1 + 2.0 * q.h2 * t_hit));
    *ok = 1;
    return s + (m + dm) * v;
}

/* image points (n x 2: line, sample) -> ECEF (n x 3) on the DEM, or (lon, lat degrees, h)
 * when out_geodetic; NaN where the ray misses. method 0: the safe march; 1: the pyramid march
 * (dmax, pyr, lv, levels as above), the safe march for the rays it leaves; 2: the pyramid
 * march alone, NaN for the rays it leaves (the tests count them). ref_*: a point near the
 * rays (the host gives the DEM window's centre): lon, lat (radians), their cos and sin (any
 * point gives the same values to rounding: the small-angle series falls back to atan2 beyond
 * 1e-2 rad). */
__kernel void ray_dem(__global const double *pts, __global double *out, int n, TABLE_ARGS,
                      __global const float *dem, int rows, int cols, double lon0, double dlon,
                      double lat0, double dlat, double h_min, double h_max, double max_slope,
                      double cell_m, double hit_tol, double min_step, int march_max_iter,
                      int method, __global const float *dmax, __global const float *pyr,
                      __constant int *lv, int levels, int out_geodetic, double ref_lon,
                      double ref_lat, double ref_clon, double ref_slon, double ref_clat,
                      double ref_slat) {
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
        int ok = 0;
        double3 g = (double3)(NAN, NAN, NAN);
        if (method >= 1)
            p = ray_intersect_pyramid(s, v, RAY_DEM_WINDOW, h_min, h_max, dmax, pyr, lv, levels,
                                      (double3)(ref_clon, ref_slon, 0.0),
                                      (double3)(ref_clat, ref_slat, 0.0),
                                      (double3)(ref_lon, ref_lat, 0.0), &g, &ok);
        if (!ok && method < 2) {
            p = ray_intersect(s, v, RAY_DEM_WINDOW, h_min, h_max, max_slope, cell_m, hit_tol,
                              min_step, march_max_iter);
            if (out_geodetic && isfinite(p.x)) g = ray_ecef_to_geodetic(p);
        }
        if (out_geodetic) p = (double3)(g.x / DEG2RAD, g.y / DEG2RAD, g.z);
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
